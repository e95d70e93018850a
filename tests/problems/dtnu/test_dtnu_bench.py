"""``maneuver bench dtnu`` with a fake stack: CSV, resume, curves, report, PNG, paths."""

from __future__ import annotations

from pathlib import Path

import pytest

from maneuver.errors import InputError
from maneuver.problems.dtnu.experiments import bench, benchmark_data
from maneuver.problems.dtnu.status import DtnuStatus
from maneuver.result import Result


class FakeStack:
    """Instance i: i % 3 == 0 strategy, 1 not R-TDC, 2 time-out; takes i + 0.5 s."""

    def __init__(self, name: str, calls: list[str]) -> None:
        self.name = name
        self.calls = calls

    def solve(self, dtnu, budget) -> Result:
        self.calls.append(dtnu.name)
        if "#" not in dtnu.name:  # the Cimatti et al. example
            return Result(DtnuStatus.CONTROLLABLE, solution={"text": "STRATEGY-TEXT"},
                          stats={"nodes": 3, "total_seconds": 0.01})
        index = int(dtnu.name.rsplit("#", 1)[1])
        status = (DtnuStatus.CONTROLLABLE, DtnuStatus.NOT_CONTROLLABLE,
                  DtnuStatus.UNKNOWN)[index % 3]
        seconds = budget.time_limit if status is DtnuStatus.UNKNOWN else index + 0.5
        return Result(status, stats={"nodes": 10 * index, "total_seconds": seconds})


@pytest.fixture
def benchmarks(thesis_benchmarks) -> Path:
    return thesis_benchmarks(12)


@pytest.fixture
def calls(fake_stacks) -> list[str]:
    made: list[str] = []
    fake_stacks(lambda name: FakeStack(name, made))
    return made


def test_run_writes_csv_report_plot_and_resumes(benchmarks, calls, tmp_path, capsys, parse,
                                                csv_rows):
    out = tmp_path / "out"
    argv = ("--benchmarks", "B1,B2", "--sample", "6", "--stacks", "dtnu/ts,dtnu/ts-plain",
            "--out", str(out))
    assert bench.run(parse(*argv), host=None) == 0
    measured = csv_rows(out / "dtnu.csv")
    assert len(measured) == 2 * 6 * 2
    first = next(r for r in measured if r["benchmark"] == "B1" and r["instance"] == "4")
    assert first["status"] == "not_controllable"
    assert float(first["seconds"]) == 4.5 and first["nodes"] == "40"
    assert first["time_limit"] == "30.0" and first["file"] == "10-20.txt"
    assert {float(r["time_limit"]) for r in measured if r["benchmark"] == "B2"} == {60.0}
    stdout = capsys.readouterr().out
    assert "STRATEGY-TEXT" in stdout
    assert "thesis Figure 6.7" in stdout and "thesis Figure 6.8" in stdout
    assert "MPNN-TS-15 solves +91% instances over TS" in stdout
    assert "target: decided >= 50% of B1 within 10 s: dtnu/ts 4/6 = 66.7% -> met" in stdout
    assert "gain of dtnu/ts over dtnu/ts-plain at the time-out: +0%" in stdout
    assert (out / "dtnu-B1.png").stat().st_size > 1000
    assert (out / "dtnu-B2.png").stat().st_size > 1000
    assert "STRATEGY-TEXT" in (out / "dtnu.txt").read_text()

    before = len(calls)
    assert bench.run(parse(*argv, "--resume"), host=None) == 0
    assert len(calls) == before + 1  # only the example is solved again
    assert csv_rows(out / "dtnu.csv") == measured


def test_curve_counts_decided_and_strategies_within_allocated_time():
    statuses = ["controllable", "not_controllable", "unknown", "controllable", "error"]
    seconds = [0.4, 1.5, 30.0, 9.0, 0.1]
    data = [{"status": s, "seconds": t, "time_limit": 30} for s, t in zip(statuses, seconds,
                                                                       strict=True)]
    assert benchmark_data.curve(data, [0.1, 1, 2, 10, 30]) == [
        (0.1, 0, 0), (1, 1, 1), (2, 2, 1), (10, 3, 2), (30, 3, 2)]
    assert benchmark_data.outcome_counts(data) == {"strategy": 2, "not_rtdc": 1, "timeout": 1,
                                          "error": 1, "late": 0}
    assert benchmark_data.curve_grid(30.0) == [0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0]
    assert benchmark_data.curve_grid(45.0)[-2:] == [30.0, 45.0]


def test_report_prints_thesis_values_and_target():
    data = [{"benchmark": "B3", "instance": i, "stack": "dtnu/ts",
             "status": "controllable" if i < 3 else "unknown",
             "seconds": float(i + 1) if i < 3 else 180.0, "time_limit": 180.0}
            for i in range(5)]
    lines = bench.benchmark_report("B3", data, ["dtnu/ts"], 180.0)
    text = "\n".join(lines)
    assert "time-out 180 s (thesis Figure 6.9: 500 instances, 180 s)" in text
    decided = next(line for line in lines if line.startswith("dtnu/ts decided"))
    assert decided.split()[-1] == "3"
    ts = next(line for line in lines if line.startswith("thesis TS "))
    assert ts.split()[-1] == "2"
    mpnn = next(line for line in lines if line.startswith("thesis MPNN-TS-120"))
    assert mpnn.split()[-1] == "25"
    pydc = next(line for line in lines if line.startswith("thesis PYDC-SMT"))
    assert set(pydc.split()[1:]) == {"PYDC-SMT", "0"}
    assert "target" not in text  # B3 has no target
    short = bench.benchmark_report("B1", [dict(r, benchmark="B1") for r in data],
                                   ["dtnu/ts"], 5.0)
    assert any("not computed (time-out 5 s < 10 s)" in line for line in short)


def test_default_time_limits_and_override(parse):
    assert [benchmark_data.time_limit_of(n, parse()) for n in ("B1", "B2", "B3")] == [
        30.0, 60.0, 180.0]
    assert benchmark_data.time_limit_of("B3", parse("--time-limit", "5")) == 5.0


def test_benchmark_directory_from_environment(benchmarks):
    assert benchmark_data.benchmark_directory() == benchmarks
    assert benchmark_data.benchmark_file("B3", benchmarks) == benchmarks / "25-30.txt"


def test_benchmark_directory_errors(tmp_path, monkeypatch):
    monkeypatch.setenv(benchmark_data.ENVIRONMENT_VARIABLE, str(tmp_path / "nowhere"))
    with pytest.raises(InputError, match="MANEUVER_DTNU_BENCHMARKS"):
        benchmark_data.benchmark_directory()
    monkeypatch.delenv(benchmark_data.ENVIRONMENT_VARIABLE)
    monkeypatch.setattr(benchmark_data, "DEFAULT_DIRECTORIES", (tmp_path / "a", tmp_path / "b"))
    with pytest.raises(InputError, match="not found"):
        benchmark_data.benchmark_directory()
    monkeypatch.setattr(benchmark_data, "DEFAULT_DIRECTORIES", (tmp_path / "a", tmp_path))
    assert benchmark_data.benchmark_directory() == tmp_path
    with pytest.raises(InputError, match="benchmark B1 file is missing"):
        benchmark_data.benchmark_file("B1", tmp_path)
    with pytest.raises(InputError, match="unknown DTNU benchmark"):
        benchmark_data.benchmark_file("B4", tmp_path)


def test_crashing_solve_is_recorded_as_error(benchmarks, fake_stacks, tmp_path, parse,
                                             csv_rows):
    class Broken:
        def solve(self, dtnu, budget):
            if "#" not in dtnu.name:
                return Result(DtnuStatus.CONTROLLABLE, solution={"text": "S"})
            raise RuntimeError("boom")

    fake_stacks(lambda name: Broken())
    out = tmp_path / "out"
    assert bench.run(parse("--benchmarks", "B1", "--sample", "2", "--out", str(out)), None) == 1
    assert {(r["status"], r["message"]) for r in csv_rows(out / "dtnu.csv")} == {
        ("error", "RuntimeError: boom")}
