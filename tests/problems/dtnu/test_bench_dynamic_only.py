"""``maneuver bench dtnu --dynamic-only`` and the hard-core columns and report: DTNUs of
the §6.2.5 generator proven not strongly controllable, named ``B2-dynamic``; which
part of a solve answered (``answered_by``, ``proof``) and the hard-core block."""

from __future__ import annotations

import csv
import re

import pytest

from maneuver.budget import Budget
from maneuver.cli.main import main
from maneuver.plotting import pyplot_or_none
from maneuver.problems.dtnu.dynamic_only import leaf_solver_of
from maneuver.problems.dtnu.experiments import (
    bench,
    benchmark_data,
    dynamic_benchmarks,
    guided_bench,
    guided_plan,
)
from maneuver.problems.dtnu.experiments.hard_core import ANSWERED_BY, answered_by
from maneuver.problems.dtnu.solvers.rtdc import NOT_RTDC_PROOF, RULE_WAITS, UNIT_WAITS
from maneuver.problems.dtnu.solvers.state import compile_dtnu
from maneuver.problems.dtnu.solvers.strong import check_strong
from maneuver.problems.dtnu.status import DtnuStatus
from maneuver.result import Result
from maneuver.stack import load_stack

UNIT_PROOF = NOT_RTDC_PROOF.format(waits=UNIT_WAITS.format(unit="1"))
RULE_PROOF = (NOT_RTDC_PROOF.format(waits=RULE_WAITS)
              + "; not strongly controllable either (exact check)")
QUICK = ("--benchmarks", "B2", "--sample", "2", "--time-limit", "0.5")


@pytest.fixture(autouse=True)
def no_configured_data(monkeypatch):
    """Neither data variable set: ``--dynamic-only`` must not look for files."""
    monkeypatch.delenv(benchmark_data.DATA_VARIABLE, raising=False)
    monkeypatch.delenv(benchmark_data.ENVIRONMENT_VARIABLE, raising=False)


def hard_core(report: str, name: str) -> dict[str, tuple[list[int], dict[str, int]]]:
    """The block of ``name``: per stack, [instances, strategy, not R-TDC, open, error]
    and the count of each proof line."""
    lines = report[report.index(f"hard core of {name}:"):].splitlines()[2:]
    found: dict[str, tuple[list[int], dict[str, int]]] = {}
    stack = ""
    for line in lines:
        if line.startswith("  ") and not line.startswith("    "):
            break
        proof = re.fullmatch(r"    not R-TDC, (\d+): (.*)", line)
        if proof:
            found[stack][1][proof[2]] = int(proof[1])
        elif not line.startswith("    "):
            stack, *numbers = line.rsplit(maxsplit=5)
            found[stack] = ([int(n) for n in numbers], {})
    return found


def check_block_adds_up(block: dict[str, tuple[list[int], dict[str, int]]]) -> None:
    for stack, (numbers, proofs) in block.items():
        instances, strategy, not_rtdc, open_, error = numbers
        assert instances == strategy + not_rtdc + open_ + error, stack
        assert sum(proofs.values()) == not_rtdc, stack


def check_columns(row: dict[str, str]) -> None:
    """``answered_by`` and ``proof`` agree with the status."""
    assert row["answered_by"] in ANSWERED_BY
    if row["status"] == DtnuStatus.CONTROLLABLE.value:
        assert row["answered_by"] != "none" and row["proof"] == ""
    elif row["status"] == DtnuStatus.NOT_CONTROLLABLE.value:
        assert row["answered_by"] in ("rule_wait_search", "unit_wait_search")
        assert row["proof"].startswith("no R-TDC strategy")
    else:
        assert row["answered_by"] == "none" and row["proof"] == ""


# -- which part answered ---------------------------------------------------------------

@pytest.mark.parametrize(("status", "stats", "expected"), [
    ("controllable", {"strong_controllability": "strong", "nodes": 0}, "strong_check"),
    ("controllable", {"strong_controllability": "not_strong", "nodes": 9}, "rule_wait_search"),
    ("controllable", {"nodes": 9, "unit_wait_search": {"truth": "true"}}, "unit_wait_search"),
    ("controllable", {"nodes": 9, "widened_search": {"truth": "true"}}, "unit_wait_search"),
    ("not_controllable", {"proof": UNIT_PROOF}, "unit_wait_search"),
    ("not_controllable", {"proof": RULE_PROOF, "widened_search": {"truth": "unknown"}},
     "rule_wait_search"),
    ("unknown", {"proof": "undecided: time or node budget spent"}, "none"),
    ("error", {}, "none"),
])
def test_answered_by_reads_the_stats(status, stats, expected):
    assert answered_by(status, stats) == expected


# -- --dynamic-only, real stacks ---------------------------------------------------------

def test_dynamic_only_rows_are_proven_not_strong_and_resume_keeps_them(tmp_path, csv_rows,
                                                                       monkeypatch):
    out = tmp_path / "out"
    argv = ["bench", "dtnu", "--dynamic-only", *QUICK, "--stacks", "dtnu/ts,dtnu/ts-plain",
            "--out", str(out)]
    assert main(argv) == 0
    rows = csv_rows(out / "dtnu.csv")
    assert len(rows) == 2 * 2
    assert {r["benchmark"] for r in rows} == {"B2-dynamic"}
    assert all(re.fullmatch(r"B2-dynamic-\d+", r["name"]) for r in rows)
    assert {r["file"] for r in rows} == {dynamic_benchmarks.dynamic_source_label(2024)}
    for row in rows:
        check_columns(row)
        assert row["answered_by"] != "strong_check"
    # every instance is proven not strongly controllable (the check run again here)
    solver = leaf_solver_of(load_stack("dtnu/ts"))
    drawn, counts = dynamic_benchmarks.draw_dynamic_benchmark("B2", 2, 2024, solver)
    assert [d.name for d in drawn] == [r["name"] for r in rows if r["stack"] == "dtnu/ts"]
    assert counts.kept == 2 and counts.drawn == counts.kept + counts.strong + sum(
        counts.undecided.values())
    for dtnu in drawn:
        assert check_strong(compile_dtnu(dtnu), solver,
                            Budget(time_limit=60).start()).status == "not_strong"
    report = (out / "dtnu.txt").read_text()
    assert "\nB2-dynamic (thesis 6.2.5 generator, seed 2024" in report
    assert "kept only when proven not strongly controllable" in report
    assert "hard core of B2-dynamic: every one of the 2 instances" in report
    block = hard_core(report, "B2-dynamic")
    assert set(block) == {"dtnu/ts", "dtnu/ts-plain"}
    assert all(numbers[0] == 2 for numbers, _ in block.values())
    check_block_adds_up(block)
    if pyplot_or_none() is not None:
        assert (out / "dtnu-B2-dynamic.png").is_file()

    calls: list[str] = []
    real = bench.run_job
    monkeypatch.setattr(bench, "run_job", lambda job: calls.append(job.dtnu.name) or real(job))
    assert main([*argv, "--resume"]) == 0
    assert calls == []
    more = [*argv, "--resume"]
    more[more.index("2")] = "3"  # --sample 3: instances 0 and 1 the same, one more
    assert main(more) == 0
    again = csv_rows(out / "dtnu.csv")
    assert again[:4] == rows and len(again) == 6
    assert len(set(calls)) == 1 and calls[0] not in {r["name"] for r in rows}


def test_a_csv_without_the_columns_is_read_on_resume(tmp_path, csv_rows, monkeypatch):
    out = tmp_path / "out"
    argv = ["bench", "dtnu", "--dynamic-only", *QUICK, "--stacks", "dtnu/ts", "--out",
            str(out)]
    assert main(argv) == 0
    rows = csv_rows(out / "dtnu.csv")
    fields = [f for f in bench.CSV_FIELDS if f not in ("answered_by", "proof")]
    with (out / "dtnu.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    monkeypatch.setattr(bench, "run_job", lambda job: pytest.fail("measured again"))
    assert main([*argv, "--resume"]) == 0
    kept = csv_rows(out / "dtnu.csv")
    assert len(kept) == 2 and {r["answered_by"] for r in kept} == {""}
    report = (out / "dtnu.txt").read_text()
    assert "2 row(s) without answered_by" in report
    check_block_adds_up(hard_core(report, "B2-dynamic"))


@pytest.mark.parametrize(("extra", "fragment"), [
    (("--data", "somewhere"), "field '--data'"),
    (("--generate",), "field '--generate'"),
    (("--seed", "-1"), "field '--seed'"),
])
def test_contradictory_options_are_one_line(tmp_path, one_line_error, extra, fragment):
    out = tmp_path / "out"
    assert main(["bench", "dtnu", "--dynamic-only", *QUICK, *extra, "--out", str(out)]) == 2
    one_line_error(fragment)
    assert not (out / "dtnu.csv").exists()


# -- the hard core of a benchmark with strongly controllable instances -------------------

class ScriptedStack:
    """Instance 0 strong (the strong check), 1 proven not R-TDC (unit waits), 2 open,
    3 a strategy of the unit-wait search."""

    def solve(self, dtnu, budget) -> Result:
        if "#" not in dtnu.name:  # the Cimatti et al. example
            return Result(DtnuStatus.CONTROLLABLE, solution={"text": "S"})
        index = int(dtnu.name.rsplit("#", 1)[1])
        return [
            Result(DtnuStatus.CONTROLLABLE, stats={"nodes": 0, "total_seconds": 0.01,
                                                   "strong_controllability": "strong"}),
            Result(DtnuStatus.NOT_CONTROLLABLE, stats={"nodes": 5, "total_seconds": 0.1,
                                                       "proof": UNIT_PROOF}),
            Result(DtnuStatus.UNKNOWN, stats={"nodes": 5, "total_seconds": 0.2}),
            Result(DtnuStatus.CONTROLLABLE, stats={"nodes": 5, "total_seconds": 0.1,
                                                   "unit_wait_search": {"truth": "true"}}),
        ][index % 4]


def test_the_hard_core_leaves_out_what_the_strong_check_settled(tmp_path, fake_stacks,
                                                                 csv_rows):
    fake_stacks(lambda name: ScriptedStack())
    out = tmp_path / "out"
    assert main(["bench", "dtnu", "--generate", "--benchmarks", "B1", "--sample", "4",
                 "--time-limit", "1", "--out", str(out)]) == 0
    rows = csv_rows(out / "dtnu.csv")
    assert [r["answered_by"] for r in rows] == ["strong_check", "unit_wait_search", "none",
                                                "unit_wait_search"]
    assert [bool(r["proof"]) for r in rows] == [False, True, False, False]
    for row in rows:
        check_columns(row)
    report = (out / "dtnu.txt").read_text()
    assert "hard core of B1-generated: 3 of the 4 instances" in report
    block = hard_core(report, "B1-generated")
    assert block["dtnu/ts"][0] == [3, 1, 1, 1, 0]
    assert block["dtnu/ts"][1] == {
        "no R-TDC strategy with waits of at most one time unit (= 1)": 1}
    check_block_adds_up(block)


# -- --guided --dynamic-only ------------------------------------------------------------

class GuidedFake:
    """A strategy for the first DTNU drawn, a proof for the others (rule waits)."""

    def __init__(self, first: str) -> None:
        self.first = first

    def solve(self, dtnu, budget) -> Result:
        if dtnu.name == self.first:
            return Result(DtnuStatus.CONTROLLABLE, stats={"nodes": 3, "total_seconds": 0.01})
        return Result(DtnuStatus.NOT_CONTROLLABLE,
                      stats={"nodes": 3, "total_seconds": 0.01, "proof": RULE_PROOF})


def test_guided_dynamic_only_rows_and_hard_core(tmp_path, monkeypatch, csv_rows):
    model = tmp_path / "fake.pt"
    model.write_bytes(b"not a network")
    solver = leaf_solver_of(load_stack("dtnu/ts"))
    first = dynamic_benchmarks.draw_dynamic_benchmark("B2", 2, 2024, solver)[0][0].name
    monkeypatch.setattr(guided_plan, "_torch_available", lambda: True)
    monkeypatch.setattr(guided_plan, "assemble", lambda config, host=None: None)
    monkeypatch.setattr(guided_bench, "_stack_cache", {})
    monkeypatch.setattr(guided_bench, "build_stack", lambda job: GuidedFake(first))
    out = tmp_path / "out"
    assert main(["bench", "dtnu", "--guided", "--dynamic-only", *QUICK, "--depths", "3",
                 "--perroquet-pairs", "none", "--architectures", "none", "--model",
                 str(model), "--out", str(out)]) == 0
    rows = csv_rows(out / "dtnu-guided.csv")
    assert {r["benchmark"] for r in rows} == {"B2-dynamic"} and len(rows) == 2 * 3
    for row in rows:
        check_columns(row)
    assert {r["answered_by"] for r in rows} == {"rule_wait_search"}
    report = (out / "dtnu-guided.txt").read_text()
    assert "kept only when proven not strongly controllable" in report
    block = hard_core(report, "B2-dynamic")
    assert set(block) == {"dtnu/ts", "dtnu/ts-plain", "MPNN-TS-3"}
    for numbers, proofs in block.values():
        assert numbers == [2, 1, 1, 0, 0]
        assert proofs == {"no R-TDC strategy with the rule waits, not strongly "
                          "controllable either": 1}
    check_block_adds_up(block)
