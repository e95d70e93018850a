"""``maneuver generate dtnu --not-strong``, ``--size``, the thesis text and the labelled
folder (docs/problems/dtnu.md, "Dynamic-only DTNUs"; thesis §2.6, §6.2.5, §6.2.6).

Every kept DTNU is proven not strongly controllable twice: by the search's exact
check on another DTN backend, and by a HiGHS model written here (a schedule and, for
every combination of interval ends, one conjunct per constraint: infeasible means no
fixed schedule works even for those realizations).
"""

from __future__ import annotations

import csv
import itertools
import json
from pathlib import Path
from typing import Any

import highspy
import pytest

import maneuver.stack
from maneuver.budget import Budget
from maneuver.cli.main import main
from maneuver.plugins.backends.temporal.dispatch import solve_dtn
from maneuver.problems.dtnu.experiments.generated_benchmarks import generator_config
from maneuver.problems.dtnu.formats.io import read_dtnus
from maneuver.problems.dtnu.formats.thesis_format import dumps_thesis, loads_thesis
from maneuver.problems.dtnu.generators import SIZE_PRESETS
from maneuver.problems.dtnu.model import DTNU
from maneuver.problems.dtnu.solvers.state import compile_dtnu
from maneuver.problems.dtnu.solvers.strong import check_strong

INF = float("inf")
SMALL = ["--controllables", "3-5", "--uncontrollables", "1-2", "--disjuncts", "1-2"]


def generate(*options: str) -> int:
    """The exit code of ``maneuver generate dtnu OPTIONS`` (argparse's own errors
    leave through ``SystemExit``)."""
    try:
        return main(["generate", "dtnu", *options])
    except SystemExit as exit_:
        return int(exit_.code or 0)


def ends_model_feasible(dtnu: DTNU) -> bool:
    """Is there a schedule (times in [0, 10^4]) and, for every combination of the
    links' interval ends, a conjunct of each constraint that holds? Big-M on HiGHS."""
    column = {a: i for i, a in enumerate(dtnu.controllables)}
    per_link = [[(lk, v) for piece in lk.intervals for v in piece] for lk in dtnu.links]
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    for _ in dtnu.controllables:
        h.addVar(0.0, 1e4)
    columns = len(dtnu.controllables)
    big = 1e5
    for combination in itertools.product(*per_link):
        duration = {lk.uncontrollable: (lk.activator, float(v)) for lk, v in combination}

        def term(v: str | None, duration: dict[str, tuple[str, float]] = duration
                 ) -> tuple[int | None, float]:
            if v is None:
                return None, 0.0
            if v in column:
                return column[v], 0.0
            activator, d = duration[v]
            return column[activator], d

        for constraint in dtnu.constraints:
            choices = []
            for c in constraint.conjuncts:
                (cl, dl), (ce, de) = term(c.later), term(c.earlier)
                h.addVar(0.0, 1.0)
                h.changeColIntegrality(columns, highspy.HighsVarType.kInteger)
                z, columns = columns, columns + 1
                choices.append(z)
                low, high = float(c.lower) - dl + de, float(c.upper) - dl + de
                cols = [x for x in (cl, ce) if x is not None and cl != ce]
                coef = [1.0 if x == cl else -1.0 for x in cols]
                if low != -INF:
                    h.addRow(low - big, INF, len(cols) + 1, [*cols, z], [*coef, -big])
                if high != INF:
                    h.addRow(-INF, high + big, len(cols) + 1, [*cols, z], [*coef, big])
            h.addRow(1.0, INF, len(choices), choices, [1.0] * len(choices))
    h.run()
    return h.getModelStatus() == highspy.HighsModelStatus.kOptimal


def test_kept_dtnus_are_seeded_and_proven_not_strong(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    first, again = tmp_path / "a.json", tmp_path / "b.json"
    assert generate(*SMALL, "--not-strong", "--count", "6", "--seed", "3", "-o",
                    str(first)) == 0
    out = capsys.readouterr().out
    assert "6 kept (proven not strongly controllable)" in out
    assert "rejected as strongly controllable" in out and "undecided" in out
    assert generate(*SMALL, "--not-strong", "--count", "6", "--seed", "3", "-o",
                    str(again)) == 0
    assert first.read_text() == again.read_text()
    kept = read_dtnus(first)
    assert len(kept) == 6 and len({d.name for d in kept}) == 6
    for dtnu in kept:
        outcome = check_strong(compile_dtnu(dtnu), lambda dtn, d: solve_dtn(dtn, d, "milp"),
                               Budget(time_limit=30).start())
        assert outcome.status == "not_strong", (dtnu.name, outcome.reason)
        assert not ends_model_feasible(dtnu), dtnu.name
    # a smaller count keeps the first DTNUs of the larger one (one stream per draw)
    fewer = tmp_path / "c.json"
    assert generate(*SMALL, "--not-strong", "--count", "2", "--seed", "3", "-o",
                    str(fewer)) == 0
    assert read_dtnus(fewer) == kept[:2]


def test_the_sizes_are_the_thesis_benchmarks(tmp_path: Path) -> None:
    for name in ("B1", "B2", "B3"):
        assert SIZE_PRESETS[name] == generator_config(name)
    path = tmp_path / "b1.json"
    assert generate("--size", "B1", "--count", "3", "--seed", "1", "-o", str(path)) == 0
    for dtnu in read_dtnus(path):
        assert 10 <= len(dtnu.controllables) <= 20 and 1 <= len(dtnu.uncontrollables) <= 3
        assert all(2 <= len(c.conjuncts) <= 3 for c in dtnu.constraints)
    assert SIZE_PRESETS["XXL"].controllables == (40, 50)


def test_the_thesis_text_reads_back_as_the_same_dtnus(tmp_path: Path) -> None:
    text, data = tmp_path / "set.txt", tmp_path / "set.json"
    for path in (text, data):
        assert generate(*SMALL, "--count", "4", "--seed", "9", "-o", str(path)) == 0
    assert text.read_text().startswith("Set of controllables = [0, ")
    from_text, from_json = read_dtnus(text), read_dtnus(data)
    assert [renumbered(d) for d in from_json] == from_text
    assert dumps_thesis(loads_thesis(text.read_text())) == text.read_text()


def renumbered(dtnu: DTNU) -> DTNU:
    """``dtnu`` with timepoint ``i`` named ``str(i)``, as the thesis text names it."""
    from dataclasses import replace

    name = {v: str(i) for i, v in enumerate(dtnu.timepoints)}
    constraints = tuple(replace(c, label="", conjuncts=tuple(
        replace(k, later=name[k.later], earlier=None if k.earlier is None else name[k.earlier])
        for k in c.conjuncts)) for c in dtnu.constraints)
    links = tuple(replace(lk, label="", activator=name[lk.activator],
                          uncontrollable=name[lk.uncontrollable]) for lk in dtnu.links)
    return DTNU(tuple(name[a] for a in dtnu.controllables),
                tuple(name[u] for u in dtnu.uncontrollables), constraints, links)


def rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


class _StopAfter:
    """A stack whose ``solve`` raises ``KeyboardInterrupt`` after ``calls`` solves."""

    def __init__(self, stack: Any, calls: int) -> None:
        self.stack, self.calls, self.name = stack, calls, stack.name
        self.components = stack.components

    def solve(self, instance: Any, budget: Any = None) -> Any:
        if self.calls == 0:
            raise KeyboardInterrupt
        self.calls -= 1
        return self.stack.solve(instance, budget)


def test_the_labelled_folder_resumes_after_ctrl_c(tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "set"
    command = [*SMALL, "--not-strong", "--count", "3", "--seed", "3", "--label", "2",
               "-o", str(folder)]
    real = maneuver.stack.load_stack
    monkeypatch.setattr(maneuver.stack, "load_stack",
                        lambda name, host=None: _StopAfter(real(name, host=host), 1))
    assert generate(*command) == 130
    assert "1 of 3 DTNUs labelled" in capsys.readouterr().err
    assert len(rows(folder / "labels.csv")) == 1
    assert json.loads((folder / "labels.json").read_text())["labelled"] == 1
    first = rows(folder / "labels.csv")[0]
    monkeypatch.setattr(maneuver.stack, "load_stack", real)
    assert generate(*command) == 0
    assert "read again" in capsys.readouterr().out
    labelled = rows(folder / "labels.csv")
    assert len(labelled) == 3 and labelled[0] == first
    assert sorted(int(r["index"]) for r in labelled) == [0, 1, 2]
    summary = json.loads((folder / "labels.json").read_text())
    assert summary["labelled"] == 3 and summary["stack"] == "dtnu/ts"
    for row in labelled:
        assert row["status"] in {"controllable", "not_controllable", "unknown"}
        assert row["proof_class"] != "strong_schedule"  # none is strongly controllable
    assert read_dtnus(folder / "dtnus.txt") == [renumbered(d)
                                                for d in read_dtnus(folder / "dtnus.json")]
    manifest = json.loads((folder / "generation.json").read_text())
    assert manifest["counts"]["kept"] == 3 and manifest["options"]["seed"] == 3


@pytest.mark.parametrize(("options", "fragments"), [
    (["--not-strong", "--count", "5", "--max-draws", "1"], ["--max-draws", "kept 0 of the 5"]),
    (["--max-draws", "5"], ["--max-draws", "--not-strong"]),
    (["--not-strong", "--max-draws", "0"], ["--max-draws", "at least 1"]),
    (["--not-strong", "--strong-time-limit", "0"], ["--strong-time-limit"]),
    (["--label", "-1"], ["--label"]),
    (["--size", "B9"], ["--size", "B9"]),
    (["--uncontrollables", "6-7"], ["--uncontrollables"]),
])
def test_bad_options_are_one_line_and_write_nothing(tmp_path: Path, options: list[str],
                                                    fragments: list[str],
                                                    one_line_error) -> None:
    path = tmp_path / "never.json"
    assert generate(*SMALL, *options, "-o", str(path)) == 2
    one_line_error(*fragments)
    assert not path.exists()


def test_label_needs_a_folder(tmp_path: Path, one_line_error) -> None:
    assert generate(*SMALL, "--label", "1", "-o", str(tmp_path / "set.json")) == 2
    one_line_error("--label writes a folder")


def test_a_folder_of_other_options_is_refused(tmp_path: Path, one_line_error,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "set"
    assert generate(*SMALL, "--count", "2", "--seed", "1", "-o", f"{folder}/") == 0
    assert (folder / "dtnus.json").exists() and (folder / "dtnus.txt").exists()
    capsys.readouterr()
    assert generate(*SMALL, "--count", "2", "--seed", "2", "-o", f"{folder}/") == 2
    one_line_error("other options", "seed 1 there, 2 here")


def test_proof_class_reads_both_unit_wait_searches() -> None:
    """A strategy or a proof of the unit-wait search is named so whether it ran after
    a failed rule search or in the rest of the limit of one cut short (the same
    reading as the bench's ``answered_by``)."""
    from maneuver.problems.dtnu.dynamic_only import proof_class
    from maneuver.problems.dtnu.solvers.rtdc import NOT_RTDC_PROOF, RULE_WAITS, UNIT_WAITS
    from maneuver.result import Result

    unit_proof = NOT_RTDC_PROOF.format(waits=UNIT_WAITS.format(unit=1))
    rule_proof = NOT_RTDC_PROOF.format(waits=RULE_WAITS)

    def result(status: str, **stats: object) -> Result:
        return Result(status=status, objective=None, bound=None, solution=None,
                      stats=dict(stats), solver="rtdc")

    for key in ("widened_search", "unit_wait_search"):
        assert proof_class(result("controllable", nodes=5, **{key: {"truth": "true"}})) \
            == "rtdc_strategy_unit_waits"
        assert proof_class(result("not_controllable", nodes=5, proof=unit_proof,
                                  **{key: {"truth": "false", "complete": True}})) \
            == "no_rtdc_unit_waits"
    assert proof_class(result("controllable", nodes=5)) == "rtdc_strategy"
    assert proof_class(result("not_controllable", nodes=1, proof=rule_proof)) \
        == "no_rtdc_rule_waits"
