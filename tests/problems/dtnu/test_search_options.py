"""The search options ``coverage_check`` and ``rule_search_share`` (docs/problems/dtnu.md,
"Search options"): each on and off gives the same verdicts on random small DTNUs,
every ``not_controllable`` of the coverage test is confirmed by the brute-force
game search of ``test_negative_verdicts.py`` (no code shared with the search), and
every strategy passes the independent validator."""

from __future__ import annotations

import importlib.util
import random
from fractions import Fraction
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from maneuver.budget import Budget
from maneuver.plugins.backends.temporal.dispatch import solve_dtn
from maneuver.problems.dtnu.execution.strategy_validator import validate_strategy
from maneuver.problems.dtnu.model import DTNU, Conjunct, Constraint, ContingencyLink
from maneuver.problems.dtnu.solvers import rtdc
from maneuver.problems.dtnu.solvers.coverage import coverage_violated
from maneuver.problems.dtnu.solvers.rtdc import solve_rtdc
from maneuver.problems.dtnu.solvers.state import compile_dtnu
from maneuver.problems.dtnu.solvers.tree_search import RtdcTreeProblem
from maneuver.search.and_or import Truth

F = Fraction


def _load_negative_verdicts() -> ModuleType:
    """The brute-force game and the random DTNUs of the negative-verdict tests."""
    path = Path(__file__).with_name("test_negative_verdicts.py")
    spec = importlib.util.spec_from_file_location("dtnu_negative_verdict_helpers", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


NEGATIVE = _load_negative_verdicts()


def _leaf(dtn: Any, deadline: Any) -> Any:
    return solve_dtn(dtn, deadline, "auto")


def _solve(dtnu: DTNU, budget: Budget | None = None, **options: Any) -> Any:
    budget = budget if budget is not None else Budget(node_limit=3_000)
    return solve_rtdc(dtnu, budget.start(), leaf_solver=_leaf, **options)


def _root_violated(dtnu: DTNU) -> bool:
    compiled = compile_dtnu(dtnu)
    state = RtdcTreeProblem(compiled, _leaf, Budget().start()).root().state
    return state.constraints is not None and bool(state.waiting) \
        and coverage_violated(compiled, state)


def _assert_valid(dtnu: DTNU, outcome: Any) -> None:
    if outcome.strategy is not None:
        report = validate_strategy(dtnu, outcome.strategy, samples=50, seed=3)
        assert not report.failures, (dtnu, report.failures[:1])


def _scaled(dtnu: DTNU, factor: int) -> DTNU:
    """``dtnu`` with every bound times ``factor`` (the game's grid made finer)."""
    constraints = tuple(Constraint(tuple(
        Conjunct(c.later, c.earlier, c.lower * factor, c.upper * factor)
        for c in constraint.conjuncts)) for constraint in dtnu.constraints)
    links = tuple(ContingencyLink(lk.activator, tuple((lo * factor, hi * factor)
                                                      for lo, hi in lk.intervals),
                                  lk.uncontrollable) for lk in dtnu.links)
    return DTNU(dtnu.controllables, dtnu.uncontrollables, constraints, links)


# -- the coverage test on hand-made DTNUs ----------------------------------------------

#: ``c`` activates ``u`` (duration in [0, 6]); ``a`` and ``b`` must both precede
#: ``u`` in their conjuncts, covering at most 2 + 1 of its 6 units.
UNCOVERED = DTNU(("c", "a", "b"), ("u",),
                 (Constraint((Conjunct("c", None, F(0), F(0)),)),
                  Constraint((Conjunct("u", "a", F(1), F(3)), Conjunct("u", "b", F(2), F(3))))),
                 (ContingencyLink("c", ((F(0), F(6)),), "u"),))

#: ``u ∈ [0, 3] ∨ u ∈ [3, 6]`` covers the whole window: the test must not fire.
COVERED = DTNU(("c",), ("u",),
               (Constraint((Conjunct("c", None, F(0), F(0)),)),
                Constraint((Conjunct("u", None, F(0), F(3)), Conjunct("u", None, F(3), F(6))))),
               (ContingencyLink("c", ((F(0), F(6)),), "u"),))


def test_uncovered_constraint_is_closed_at_the_root() -> None:
    assert _root_violated(UNCOVERED)
    on = _solve(UNCOVERED)
    off = _solve(UNCOVERED, coverage_check=False)
    assert on.status == off.status == "not_controllable"
    assert on.stats["coverage_cuts"] == 1 and on.stats["nodes"] == 1
    assert off.stats["coverage_cuts"] == 0
    # the brute-force game agrees, on the unit grid and on a grid twice finer
    assert not NEGATIVE.UnitWaitGame(UNCOVERED, horizon=12).solvable()
    assert not NEGATIVE.UnitWaitGame(_scaled(UNCOVERED, 2), horizon=20).solvable()


def test_covered_constraint_is_left_to_the_search() -> None:
    assert not _root_violated(COVERED)
    outcome = _solve(COVERED)
    assert outcome.status == "controllable"
    _assert_valid(COVERED, outcome)


def test_a_positive_lower_bound_is_required() -> None:
    """``u - a ∈ [0, 1]``: ``a`` may react to ``u`` at the same instant, so the
    conjunct may hold on every occurrence: no verdict from the test."""
    reactive = DTNU(("c", "a"), ("u",),
                    (Constraint((Conjunct("c", None, F(0), F(0)),)),
                     Constraint((Conjunct("u", "a", F(0), F(1)),))),
                    (ContingencyLink("c", ((F(0), F(6)),), "u"),))
    assert not _root_violated(reactive)
    outcome = _solve(reactive)
    assert outcome.status == "controllable"
    _assert_valid(reactive, outcome)


# -- random small DTNUs: verdicts with the option on and off ---------------------------

@pytest.mark.parametrize("chunk", range(2))
def test_coverage_check_changes_no_verdict(chunk: int) -> None:
    rng = random.Random(4400 + chunk)
    fired = checked = 0
    for _ in range(40):
        dtnu = NEGATIVE.random_dtnu(rng, (2, 3), (1, 2), 8, disjuncts=(1, 3),
                                    constraints=(2, 4))
        on = _solve(dtnu)
        off = _solve(dtnu, coverage_check=False)
        if "unknown" not in (on.status, off.status):
            assert on.status == off.status, dtnu
        for outcome in (on, off):
            _assert_valid(dtnu, outcome)
        if _root_violated(dtnu):
            fired += 1
            assert on.status == "not_controllable", dtnu
        if on.status == "not_controllable" and len(dtnu.uncontrollables) == 1:
            checked += 1
            assert not NEGATIVE.UnitWaitGame(dtnu, horizon=20).solvable(), dtnu
    assert fired >= 2 and checked >= 3, (fired, checked)


def test_coverage_fires_only_where_the_game_has_no_strategy() -> None:
    """DTNUs drawn until the test fires at the root: the game must lose each."""
    rng = random.Random(5150)
    found = 0
    for _ in range(400):
        dtnu = NEGATIVE.random_dtnu(rng, (2, 3), (1, 1), 8, disjuncts=(1, 2),
                                    constraints=(1, 3))
        if not _root_violated(dtnu):
            continue
        found += 1
        assert not NEGATIVE.UnitWaitGame(dtnu, horizon=20).solvable(), dtnu
        if found == 8:
            break
    assert found >= 6


# -- rule_search_share ----------------------------------------------------------------

def test_rule_search_share_changes_no_verdict() -> None:
    rng = random.Random(6262)
    for _ in range(40):
        dtnu = NEGATIVE.random_dtnu(rng, (2, 4), (1, 2), 10, disjuncts=(1, 2))
        whole = _solve(dtnu, Budget(time_limit=5, node_limit=3_000))
        shared = _solve(dtnu, Budget(time_limit=5, node_limit=3_000), rule_search_share=0.5)
        if "unknown" not in (whole.status, shared.status):
            assert whole.status == shared.status, dtnu
        _assert_valid(dtnu, whole)
        _assert_valid(dtnu, shared)


#: ``a`` must follow ``u`` by 1 to 2: the rule waits see ``u`` only to within 5
#: units (no strategy), waits of one unit see it to within 1.
FOLLOW = DTNU(("c", "a"), ("u",),
              (Constraint((Conjunct("c", None, F(0), F(0)),)),
               Constraint((Conjunct("a", "u", F(1), F(2)),))),
              (ContingencyLink("c", ((F(10), F(15)),), "u"),))


def test_unit_wait_search_takes_over_a_cut_short_rule_search(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The rule search cut short (simulated: its outcome made unknown) hands over to
    the unit-wait search, whose strategy is reported and validated."""
    original = rtdc._run_search

    def cut_short(compiled: Any, settings: Any, deadline: Any,
                  longest_wait: int | None) -> Any:
        outcome, problem = original(compiled, settings, deadline, longest_wait)
        if longest_wait is None:
            outcome.truth, outcome.complete = Truth.UNKNOWN, False
        return outcome, problem

    monkeypatch.setattr(rtdc, "_run_search", cut_short)
    outcome = _solve(FOLLOW, Budget(time_limit=30), rule_search_share=0.5,
                     strong_check=False)
    assert outcome.status == "controllable"
    assert outcome.stats["unit_wait_search"]["truth"] == "true"
    _assert_valid(FOLLOW, outcome)
    monkeypatch.undo()
    whole = _solve(FOLLOW, Budget(time_limit=30), strong_check=False)
    assert "unit_wait_search" not in whole.stats
    assert whole.status == "controllable"  # through the widening, after a proof


def test_a_strategy_hundreds_of_waits_deep_is_extracted() -> None:
    """Unit waits up to time 600: the strategy is extracted without recursion and
    passes the validator."""
    late = DTNU(("c", "a"), ("u",),
                (Constraint((Conjunct("c", None, F(0), F(0)),)),
                 Constraint((Conjunct("a", "u", F(1), F(2)),))),
                (ContingencyLink("c", ((F(600), F(603)),), "u"),))
    outcome = _solve(late, Budget(time_limit=60), strong_check=False)
    assert outcome.status == "controllable"
    assert outcome.stats["widened_search"]["truth"] == "true"
    _assert_valid(late, outcome)
