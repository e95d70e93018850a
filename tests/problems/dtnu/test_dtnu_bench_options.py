"""``maneuver bench dtnu``: bad options refused up front, what was written said,
targets marked met or missed, damaged CSVs on ``--resume``."""

from __future__ import annotations

from pathlib import Path

import pytest

from maneuver.cli.main import main
from maneuver.problems.dtnu.experiments import bench, benchmark_data
from maneuver.problems.dtnu.status import DtnuStatus
from maneuver.result import Result

SHARED = Path(__file__).resolve().parents[3].parent / "shared" / "benchmarks" / "dtnu-thesis"


class FakeStack:
    """Instance i: strategy when i is even, else a time-out; takes 0.5 s."""

    def solve(self, dtnu, budget) -> Result:
        if "#" not in dtnu.name:  # the Cimatti et al. example
            return Result(DtnuStatus.CONTROLLABLE, solution={"text": "S"},
                          stats={"total_seconds": 0.01})
        index = int(dtnu.name.rsplit("#", 1)[1])
        if index % 2:
            return Result(DtnuStatus.UNKNOWN, stats={"total_seconds": budget.time_limit})
        return Result(DtnuStatus.CONTROLLABLE, stats={"nodes": 1, "total_seconds": 0.5})


@pytest.fixture
def fake(thesis_benchmarks, fake_stacks) -> Path:
    """Tiny benchmark files (``$MANEUVER_DTNU_BENCHMARKS``) and a fake stack."""
    directory = thesis_benchmarks(4)
    fake_stacks(lambda name: FakeStack())
    return directory


def bench_dtnu(out: Path, *extra: str) -> int:
    return main(["bench", "dtnu", "--out", str(out), "--benchmarks", "B1", "--sample", "2",
                 "--time-limit", "0.2", *extra])


@pytest.mark.parametrize(("option", "value"), [
    ("--time-limit", "-1"), ("--time-limit", "0"), ("--time-limit", "nan"),
    ("--workers", "0"), ("--workers", "-1"), ("--sample", "0"), ("--sample", "-3"),
    ("--benchmarks", "B4"), ("--benchmarks", "B1,X"), ("--benchmarks", ","),
    ("--stacks", "dtnu/nope"), ("--stacks", "itinerary/dp"), ("--stacks", ","),
])
def test_bad_option_is_one_line_exit_2_and_writes_nothing(tmp_path, one_line_error, fake,
                                                          option, value):
    out = tmp_path / "out"
    assert bench_dtnu(out, option, value) == 2
    one_line_error(option)
    assert not out.exists()


def test_options_are_checked_before_the_benchmark_files_are_looked_for(tmp_path, one_line_error,
                                                                       monkeypatch):
    monkeypatch.setenv(benchmark_data.ENVIRONMENT_VARIABLE, str(tmp_path / "nowhere"))
    assert bench_dtnu(tmp_path / "out", "--time-limit", "-1") == 2
    one_line_error("--time-limit")


def test_out_pointing_at_a_file_is_refused(tmp_path, one_line_error, fake):
    target = tmp_path / "a-file"
    target.write_text("x")
    assert bench_dtnu(target) == 2
    one_line_error("--out", "is a file")


def test_without_matplotlib_says_what_was_written(tmp_path, capsys, fake, monkeypatch):
    monkeypatch.setattr(bench, "pyplot_or_none", lambda: None)
    out = tmp_path / "out"
    assert bench_dtnu(out) == 0
    wrote = [line for line in capsys.readouterr().out.splitlines() if line.startswith("wrote ")]
    assert wrote == [f"wrote {out / 'dtnu.csv'} and {out / 'dtnu.txt'}"]
    assert not list(out.glob("*.png"))


def test_with_matplotlib_names_each_png(tmp_path, capsys, fake):
    pytest.importorskip("matplotlib")
    out = tmp_path / "out"
    assert main(["bench", "dtnu", "--out", str(out), "--benchmarks", "B1,B2", "--sample", "2",
                 "--time-limit", "0.2"]) == 0
    stdout = capsys.readouterr().out
    assert (f"wrote {out / 'dtnu.csv'}, {out / 'dtnu.txt'}, {out / 'dtnu-B1.png'} and "
            f"{out / 'dtnu-B2.png'}") in stdout


def test_target_says_met_or_missed(tmp_path, capsys, fake):
    out = tmp_path / "out"
    # B1: 2 of 4 decided within 10 s, 50% -> met
    assert main(["bench", "dtnu", "--out", str(out), "--benchmarks", "B1", "--sample", "4",
                 "--time-limit", "10"]) == 0
    assert "target: decided >= 50% of B1 within 10 s: dtnu/ts 2/4 = 50.0% -> met" \
        in capsys.readouterr().out
    rows = [{"benchmark": "B1", "instance": i, "stack": "dtnu/ts",
             "status": "controllable" if i == 0 else "unknown",
             "seconds": 1.0 if i == 0 else 30.0, "time_limit": 30.0} for i in range(4)]
    lines = bench.benchmark_report("B1", rows, ["dtnu/ts"], 30.0)
    assert "  target: decided >= 50% of B1 within 10 s: dtnu/ts 1/4 = 25.0% -> missed" in lines
    late = [dict(r, status="controllable", seconds=12.0) for r in rows]  # after 10 s
    assert any(line.endswith("0/4 = 0.0% -> missed")
               for line in bench.benchmark_report("B1", late, ["dtnu/ts"], 30.0))


def test_resume_drops_a_torn_last_row_and_measures_it_again(tmp_path, capsys, fake):
    out = tmp_path / "out"
    assert bench_dtnu(out) == 0
    path = out / "dtnu.csv"
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:-1]) + lines[-1][:5])  # "B1,10" of the last row
    capsys.readouterr()
    assert bench_dtnu(out, "--resume") == 0
    assert f"maneuver: warning: dropped a torn last row of {path}" in capsys.readouterr().err
    again = path.read_text().splitlines(keepends=True)
    assert len(again) == len(lines) and sorted(again) == sorted(lines)


def test_resume_refuses_a_foreign_csv(tmp_path, one_line_error, fake):
    out = tmp_path / "out"
    out.mkdir()
    foreign = "table,graph,k\nA,terrain-22,5\n"
    (out / "dtnu.csv").write_text(foreign)
    assert bench_dtnu(out, "--resume") == 2
    one_line_error(str(out / "dtnu.csv"), "missing columns benchmark, file, instance")
    assert (out / "dtnu.csv").read_text() == foreign
    assert not (out / "dtnu.txt").exists()


@pytest.mark.skipif(not (SHARED / "10-20.txt").is_file(),
                    reason=f"the thesis' DTNU benchmarks are absent ({SHARED})")
def test_thesis_files_with_a_real_stack_resume_after_a_torn_row(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv(benchmark_data.ENVIRONMENT_VARIABLE, str(SHARED))
    out = tmp_path / "out"
    assert bench_dtnu(out) == 0
    path = out / "dtnu.csv"
    lines = path.read_text().splitlines(keepends=True)
    assert len(lines) == 3
    path.write_text("".join(lines[:-1]) + lines[-1][:-9])
    assert bench_dtnu(out, "--resume") == 0
    assert "dropped a torn last row" in capsys.readouterr().err
    assert len(path.read_text().splitlines()) == 3
