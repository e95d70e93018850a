"""Strong controllability: the exact check, its strategies, and R-TDC containing it.

The six DTNUs that a fixed schedule solves and that the search once called
``not_controllable`` must be controllable under every stack, with and without the
strong-controllability check (the wait rules alone must reach them).  Every
strategy is replayed by the project's independent validator; the exact
counterexample search is checked against the definition on the points it returns.
"""

from __future__ import annotations

import itertools
import random
from fractions import Fraction
from typing import Any

import pytest

import maneuver
from maneuver.budget import Budget
from maneuver.plugins.backends.temporal.dispatch import solve_dtn
from maneuver.problems.dtnu.execution.controller import execute
from maneuver.problems.dtnu.execution.strategy_validator import validate_strategy
from maneuver.problems.dtnu.generators import GeneratorConfig, generate_dtnus
from maneuver.problems.dtnu.model import DTNU, Conjunct, Constraint, ContingencyLink
from maneuver.problems.dtnu.solvers.fixed_schedule import fixed_schedule_strategy
from maneuver.problems.dtnu.solvers.rtdc import solve_rtdc
from maneuver.problems.dtnu.solvers.state import compile_dtnu
from maneuver.problems.dtnu.solvers.strong import (
    check_strong,
    strict_difference_solution,
    uncovered_point,
)
from maneuver.problems.dtnu.strategies.tree import StrategyNode
from maneuver.testing import plugin_host_for_tests, shipped_stacks

F = Fraction
INF = float("inf")


def conj(later: str, earlier: str | None, lower: Any, upper: Any) -> Conjunct:
    return Conjunct(later, earlier, F(lower), F(upper))


def make(controllables: str, constraints: list[list[Conjunct]],
         links: list[tuple[str, list[tuple[int, int]], str]]) -> DTNU:
    return DTNU(tuple(controllables.split()), tuple(u for _, _, u in links),
                tuple(Constraint(tuple(c)) for c in constraints),
                tuple(ContingencyLink(a, tuple((F(x), F(y)) for x, y in ivs), u)
                      for a, ivs, u in links))


#: Strongly controllable DTNUs: each is solved by the fixed schedule in the comment.
FIXED_SCHEDULE_DTNUS = {
    "u in [10,10], link [5,5]": (make("a", [[conj("u", None, 10, 10)]],
                                      [("a", [(5, 5)], "u")]), {"a": 5}),
    "u in [30,35], link [6,10]": (make("a", [[conj("u", None, 30, 35)]],
                                       [("a", [(6, 10)], "u")]), {"a": 24}),
    "u - b in [7,24], link [14,30]": (make("a b", [[conj("u", "b", 7, 24)]],
                                           [("a", [(14, 30)], "u")]), {"a": 0, "b": 6}),
    "u in [30,35], a in [0,50]": (make("a", [[conj("u", None, 30, 35)],
                                             [conj("a", None, 0, 50)]],
                                       [("a", [(6, 10)], "u")]), {"a": 24}),
    "u in [30,35], a in [24,25]": (make("a", [[conj("u", None, 30, 35)],
                                              [conj("a", None, 24, 25)]],
                                        [("a", [(6, 10)], "u")]), {"a": 24}),
    "u in [0,35], link [6,10]": (make("a", [[conj("u", None, 0, 35)]],
                                      [("a", [(6, 10)], "u")]), {"a": 0}),
}


def interval_ends(dtnu: DTNU) -> list[dict[str, Fraction]]:
    per_link = [[(link.uncontrollable, v) for piece in link.intervals for v in piece
                 if v != INF] for link in dtnu.links]
    return [dict(c) for c in itertools.product(*per_link)]


def assert_validated(dtnu: DTNU, strategy: Any) -> None:
    report = validate_strategy(dtnu, strategy, samples=100)
    assert report.ok, report.failures[:1]
    for durations in interval_ends(dtnu):
        run = execute(dtnu, strategy, durations)
        assert run.ok, run.violations


@pytest.mark.parametrize("name", list(FIXED_SCHEDULE_DTNUS))
def test_the_given_fixed_schedules_are_right(name: str) -> None:
    """The witnesses of the table hold for every interval end (a sanity check of the
    table itself, with the executor's constraint check)."""
    dtnu, schedule = FIXED_SCHEDULE_DTNUS[name]
    for durations in interval_ends(dtnu):
        times = {**{a: F(t) for a, t in schedule.items()}}
        for link in dtnu.links:
            times[link.uncontrollable] = times[link.activator] + durations[link.uncontrollable]
        for constraint in dtnu.constraints:
            assert any(c.lower <= times[c.later] - (0 if c.earlier is None else
                                                     times[c.earlier]) <= c.upper
                       for c in constraint.conjuncts)


@pytest.mark.parametrize("stack", shipped_stacks(plugin_host_for_tests(), "dtnu"))
@pytest.mark.parametrize("name", list(FIXED_SCHEDULE_DTNUS))
def test_fixed_schedule_dtnus_are_controllable(stack: str, name: str) -> None:
    dtnu, _ = FIXED_SCHEDULE_DTNUS[name]
    result = maneuver.load_stack(stack).solve(dtnu, maneuver.Budget(time_limit=30))
    assert result.status == "controllable", result.stats
    strategy = StrategyNode.from_json_dag(result.solution["strategy"])
    assert_validated(dtnu, strategy)


@pytest.mark.parametrize("name", list(FIXED_SCHEDULE_DTNUS))
def test_wait_rules_alone_reach_the_fixed_schedules(name: str) -> None:
    """No strong-controllability check, no unit-wait widening: the wait rules must
    generate the waits the fixed schedule needs."""
    dtnu, _ = FIXED_SCHEDULE_DTNUS[name]
    outcome = solve_rtdc(dtnu, Budget(time_limit=30).start(),
                         leaf_solver=lambda dtn, d: solve_dtn(dtn, d, "milp"),
                         strong_check=False, widen=False)
    assert outcome.status == "controllable"
    assert outcome.stats["nodes"] > 0
    assert_validated(dtnu, outcome.strategy)


def test_strong_check_settles_them_without_search() -> None:
    for dtnu, _ in FIXED_SCHEDULE_DTNUS.values():
        outcome = solve_rtdc(dtnu, Budget(time_limit=30).start(),
                             leaf_solver=lambda dtn, d: solve_dtn(dtn, d, "auto"))
        assert outcome.status == "controllable"
        assert outcome.stats["strong_controllability"] == "strong"
        assert outcome.stats["nodes"] == 0
        assert "strongly controllable" in outcome.stats["proof"]
        assert_validated(dtnu, outcome.strategy)


# -- the exact counterexample search -------------------------------------------------

def test_uncovered_point_finds_the_gap_between_closed_intervals() -> None:
    # d ∈ [0, 10]; the conjuncts hold on [0, 3] and [4, 10]: the gap (3, 4) is open.
    point = uncovered_point(1, [[(0, 10)]], [(1, 0, 0, 3), (1, 0, 4, 10)])
    assert point is not None and 3 < point[0] < 4
    # [0, 5] and [5, 10] cover [0, 10]: no point.
    assert uncovered_point(1, [[(0, 10)]], [(1, 0, 0, 5), (1, 0, 5, 10)]) is None
    # a link of two pieces [0, 2] ∪ [8, 10] is covered by [0, 2] and [8, 10] alone.
    assert uncovered_point(1, [[(0, 2), (8, 10)]], [(1, 0, 0, 2), (1, 0, 8, 10)]) is None


def test_uncovered_point_in_two_dimensions_is_exact() -> None:
    # d1, d2 ∈ [0, 1]; covered: d1 <= d2, d1 = 1, d2 = 0.  The open triangle
    # 0 < d2 < d1 < 1 is left, and it holds no point of a half-unit grid.
    conditions = [(1, 2, -INF, 0), (1, 0, 1, 1), (2, 0, 0, 0)]
    point = uncovered_point(2, [[(0, 1)], [(0, 1)]], conditions)
    assert point is not None
    d1, d2 = point
    assert 0 < d2 < d1 < 1
    for later, earlier, low, high in conditions:
        value = (point[later - 1] if later else 0) - (point[earlier - 1] if earlier else 0)
        assert not low <= value <= high


def test_strict_difference_systems() -> None:
    assert strict_difference_solution(2, [(0, 1, 0, True), (1, 0, 0, True)]) is None  # x<y<x
    assert strict_difference_solution(2, [(0, 1, 0, True), (1, 0, 0, False)]) is None
    rng = random.Random(3)
    for _ in range(300):
        n = rng.randint(2, 4)
        arcs = [(rng.randrange(n), rng.randrange(n), rng.randint(-3, 3), rng.random() < 0.5)
                for _ in range(rng.randint(1, 6))]
        arcs = [a for a in arcs if a[0] != a[1]]
        values = strict_difference_solution(n, arcs)
        if values is None:
            # Infeasible: a cycle of negative weight or of zero weight through a strict
            # arc; check by the definition on every simple cycle (small n).
            assert _has_bad_cycle(n, arcs)
        else:
            for s, t, w, strict in arcs:
                gap = values[t] - values[s]
                assert gap < w if strict else gap <= w


def _has_bad_cycle(n: int, arcs: list[tuple[int, int, int, bool]]) -> bool:
    for length in range(1, len(arcs) + 1):
        for chosen in itertools.permutations(arcs, length):
            if all(chosen[i][1] == chosen[(i + 1) % length][0] for i in range(length)):
                weight = sum(a[2] for a in chosen)
                if weight < 0 or (weight == 0 and any(a[3] for a in chosen)):
                    return True
    return False


def test_realization_dependent_disjuncts_are_strongly_controllable() -> None:
    """``u ∈ [0, 5] ∨ u ∈ [5, 10]`` with ``u - a ∈ [0, 10]``, ``a = 0``: no single
    disjunct holds for every ``u``, yet every ``u`` satisfies one of them."""
    dtnu = make("a", [[conj("a", None, 0, 0)],
                      [conj("u", None, 0, 5), conj("u", None, 5, 10)]],
                [("a", [(0, 10)], "u")])
    compiled = compile_dtnu(dtnu)
    outcome = check_strong(compiled, lambda dtn, d: solve_dtn(dtn, d, "milp"),
                           Budget(time_limit=10).start())
    assert outcome.status == "strong"
    gap = make("a", [[conj("a", None, 0, 0)],
                     [conj("u", None, 0, 3), conj("u", None, 4, 10)]],
               [("a", [(0, 10)], "u")])
    outcome = check_strong(compile_dtnu(gap), lambda dtn, d: solve_dtn(dtn, d, "milp"),
                           Budget(time_limit=10).start())
    assert outcome.status == "not_strong"
    # and it is not controllable in any sense: nature picks u = 7/2.
    result = solve_rtdc(gap, Budget(time_limit=10).start(),
                        leaf_solver=lambda dtn, d: solve_dtn(dtn, d, "milp"))
    assert result.status == "not_controllable"


SMALL = GeneratorConfig(controllables=(2, 6), uncontrollables=(1, 2), disjuncts=(1, 3),
                        link_intervals=(1, 2), bounds=(0, 30))


@pytest.mark.parametrize("seed", range(3))
def test_strong_schedules_validate_and_not_strong_has_no_robust_schedule(seed: int) -> None:
    """On generated DTNUs: every ``strong`` schedule, written as a strategy, passes the
    validator; every ``not_strong`` is confirmed by this file's own robust-schedule
    search over an integer grid (one disjunct per constraint, all interval ends)."""
    counts = {"strong": 0, "not_strong": 0, "unknown": 0}
    for dtnu in generate_dtnus(40, seed=500 + seed, config=SMALL):
        compiled = compile_dtnu(dtnu)
        outcome = check_strong(compiled, lambda dtn, d: solve_dtn(dtn, d, "auto"),
                               Budget(time_limit=10).start())
        counts[outcome.status] += 1
        if outcome.status == "strong":
            strategy = fixed_schedule_strategy(compiled, outcome.schedule)
            assert strategy is not None
            assert_validated(dtnu, strategy)
        elif outcome.status == "not_strong" and len(dtnu.controllables) <= 3:
            assert robust_grid_schedule(dtnu, horizon=40) is None, dtnu
    assert counts["strong"] > 0 and counts["not_strong"] > 0, counts


def robust_grid_schedule(dtnu: DTNU, horizon: int) -> dict[str, int] | None:
    """An integer schedule in ``[0, horizon]`` under which each constraint has one
    conjunct holding at every combination of interval ends (hence for every
    duration), or ``None``; by enumeration."""
    ends = interval_ends(dtnu)
    activator = {link.uncontrollable: link.activator for link in dtnu.links}
    def holds(c: Conjunct, schedule: dict[str, int], durations: dict[str, Fraction]) -> bool:
        def time(v: str) -> Fraction:
            if v in schedule:
                return F(schedule[v])
            return schedule[activator[v]] + durations[v]
        value = time(c.later) - (0 if c.earlier is None else time(c.earlier))
        return c.lower <= value <= c.upper

    for values in itertools.product(range(horizon + 1), repeat=len(dtnu.controllables)):
        schedule = dict(zip(dtnu.controllables, values, strict=True))
        if all(any(all(holds(c, schedule, d) for d in ends) for c in constraint.conjuncts)
               for constraint in dtnu.constraints):
            return schedule
    return None
