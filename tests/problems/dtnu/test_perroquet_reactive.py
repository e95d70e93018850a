"""The reactive perroquet (thesis §1.1.3, §6.3; docs/problems/dtnu.md, "Dynamic-only
DTNUs"): no fixed schedule works, a reactive strategy does.

Not strongly controllable: by the exact check of the search, and by an argument
written here on the DTNU's own data (two extreme partner durations ask for two
disjoint gaps between consecutive AUGV moves). Controllable: the default stack's
strategy is replayed by the independent validator and by the executor on every
combination of interval ends.
"""

from __future__ import annotations

import itertools
import json
from fractions import Fraction

import pytest

from maneuver.budget import Budget
from maneuver.cli.main import main
from maneuver.plugins.backends.temporal.dispatch import solve_dtn
from maneuver.problems.dtnu.execution.controller import execute
from maneuver.problems.dtnu.execution.strategy_validator import validate_strategy
from maneuver.problems.dtnu.model import DTNU
from maneuver.problems.dtnu.scenarios.perroquet import (
    REACTIVE_PARTNER_DURATIONS,
    reactive_perroquet,
)
from maneuver.problems.dtnu.solvers.state import compile_dtnu
from maneuver.problems.dtnu.solvers.strong import check_strong
from maneuver.problems.dtnu.strategies.tree import StrategyNode
from maneuver.testing import plugin_host_for_tests


def follow_gaps_clash(dtnu: DTNU) -> list[str]:
    """Each ``a' - u ∈ [x, y]`` whose ``u`` is linked to a controllable ``a``: a fixed
    schedule needs ``a' - a ∈ [d + x, d + y]`` for every duration ``d`` of the link,
    so for the shortest and the longest; the constraints where those are disjoint."""
    link = dtnu.link_of
    clashes = []
    for constraint in dtnu.constraints:
        if len(constraint.conjuncts) != 1:
            continue
        (c,) = constraint.conjuncts
        if c.earlier not in link or c.later in link:
            continue
        pieces = link[c.earlier].intervals
        shortest, longest = pieces[0][0], pieces[-1][1]
        if longest + c.lower > shortest + c.upper:
            clashes.append(constraint.label)
    return clashes


@pytest.mark.parametrize("pairs", [2, 3, 6])
def test_no_fixed_schedule_works(pairs: int) -> None:
    dtnu = reactive_perroquet(pairs)
    assert len(follow_gaps_clash(dtnu)) == pairs - 1
    for method in ("auto", "milp"):
        outcome = check_strong(compile_dtnu(dtnu), lambda dtn, d, m=method: solve_dtn(dtn, d, m),
                               Budget(time_limit=30).start())
        assert outcome.status == "not_strong", (method, outcome.reason)


def _interval_ends(dtnu: DTNU) -> list[dict[str, Fraction]]:
    per_link = [[(link.uncontrollable, v) for piece in link.intervals for v in piece]
                for link in dtnu.links]
    return [dict(c) for c in itertools.product(*per_link)]


@pytest.mark.parametrize("pairs", [2, 3, 4])
def test_the_default_stack_finds_a_reactive_strategy_that_validates(pairs: int) -> None:
    from maneuver.stack import load_stack

    dtnu = reactive_perroquet(pairs)
    result = load_stack("dtnu/ts", host=plugin_host_for_tests()).solve(
        dtnu, Budget(time_limit=60))
    assert str(result.status) == "controllable", result.message
    assert result.stats["strong_controllability"] == "not_strong"
    assert not result.stats.get("widened_search"), "the wait rules alone must reach it"
    strategy = StrategyNode.from_json_dag(result.solution["strategy"])
    report = validate_strategy(dtnu, strategy, samples=300, seed=5)
    assert report.ok, report.failures[:1]
    for durations in _interval_ends(dtnu):  # every extreme outcome, by the executor
        run = execute(dtnu, strategy, durations)
        assert run.ok, (durations, run.violations)
        assert run.schedule["a1"] == 15  # the only start that dodges the exposure
        # a prompt partner: the AUGV holds until the exposure ends
        if durations["u1"] <= REACTIVE_PARTNER_DURATIONS[0][1]:
            assert run.schedule["a2"] >= 65


def test_the_command_answers_controllable(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["perroquet", "--reactive", "--pairs", "3", "--time-limit", "30",
                 "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["status"] == "controllable"
    assert result["stats"]["strong_controllability"] == "not_strong"


@pytest.mark.parametrize(("options", "fragments"), [
    (["--reactive", "--dmax", "60"], ["--dmax", "--reactive fixes"]),
    (["--reactive", "--delta1", "20"], ["--delta1"]),
    (["--reactive", "--pairs", "1"], ["pairs in 2..1000"]),
    (["--reactive", "--pairs", "1001"], ["pairs in 2..1000"]),
])
def test_bad_reactive_options_are_one_line(options: list[str], fragments: list[str],
                                           one_line_error) -> None:
    assert main(["perroquet", *options]) == 2
    one_line_error(*fragments)


def test_the_thesis_perroquet_is_unchanged() -> None:
    """Without --reactive the §6.3 values build Eq. 1.1-1.3 as before: strongly
    controllable (one fixed schedule, a1 = 15, a2 = 65)."""
    from maneuver.problems.dtnu.scenarios import THESIS_PARAMETERS, perroquet

    dtnu = perroquet(**THESIS_PARAMETERS)
    assert [link.intervals for link in dtnu.links] == [((10, 40),)] * 3
    outcome = check_strong(compile_dtnu(dtnu), lambda dtn, d: solve_dtn(dtn, d, "auto"),
                           Budget(time_limit=30).start())
    assert outcome.status == "strong"
    assert not follow_gaps_clash(dtnu)
