"""The validator plays nature adversarially: every subtly unsound strategy is caught."""

from __future__ import annotations

from fractions import Fraction

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from maneuver.problems.dtnu.execution.controller import execute
from maneuver.problems.dtnu.execution.strategy_validator import validate_strategy
from maneuver.problems.dtnu.model import DTNU, Conjunct, Constraint, ContingencyLink
from maneuver.problems.dtnu.strategies.tree import StrategyNode

F = Fraction
U: frozenset[str] = frozenset({"u"})
NONE: frozenset[str] = frozenset()
TINY = F(1, 10**6)


def dtnu_with(*constraints: tuple[str, str | None, object, object], low=1, high=3) -> DTNU:
    """``a``, ``b``, ``c`` controllable, ``u`` occurs ``[low, high]`` after ``a``."""
    return DTNU(("a", "b", "c"), ("u",),
                tuple(Constraint((Conjunct(v, w, F(x), F(y)),)) for v, w, x, y in constraints),
                (ContingencyLink("a", ((F(low), F(high)),), "u"),))


def two_waits(first_end=2, leaf_b=2, c_at=0) -> StrategyNode:
    """``a`` at 0; ``[0, first_end)`` then ``b`` at ``leaf_b`` if ``u`` came; else react."""
    late = StrategyNode(start=F(3), leaf_schedule={"b": 3})
    second = StrategyNode(start=F(first_end), end=F(3), reactions={"u": ("b",)},
                          children={U: StrategyNode(start=F(3)), NONE: late})
    return StrategyNode(start=F(0), schedule=("a", "c") if c_at == 0 else ("a",),
                        end=F(first_end),
                        children={U: StrategyNode(start=F(first_end),
                                                  leaf_schedule={"b": F(leaf_b)}),
                                  NONE: second})


def assert_caught(dtnu: DTNU, strategy: StrategyNode) -> None:
    report = validate_strategy(dtnu, strategy, samples=20)
    assert not report.ok
    for durations, violations in report.failures:
        assert execute(dtnu, strategy, durations).violations == violations


def test_valid_two_wait_strategy():
    dtnu = dtnu_with(("b", "u", 0, 1))
    report = validate_strategy(dtnu, two_waits())
    assert report.ok and report.exhaustive and report.checked >= 10


def test_violation_only_just_before_a_wait_end():
    """``b - u >= 1e-6`` fails only for ``u`` in ``(2 - 1e-6, 2)``, inside the first wait."""
    dtnu = dtnu_with(("b", "u", TINY, 2))
    strategy = StrategyNode(start=F(0), schedule=("a", "c"), end=F(2), children={
        U: StrategyNode(start=F(2), leaf_schedule={"b": F(2)}),
        NONE: StrategyNode(start=F(2), leaf_schedule={"b": 3 + TINY})})
    assert_caught(dtnu, strategy)
    report = validate_strategy(dtnu, strategy, samples=0)
    assert all(2 - TINY < d["u"] < 2 for d, _ in report.failures)


def test_leaf_time_off_by_a_tiny_fraction():
    dtnu = dtnu_with(("b", "u", 0, 1))
    assert_caught(dtnu, two_waits(leaf_b=2 + TINY))
    assert_caught(dtnu, two_waits(leaf_b=2 - TINY))


def test_missing_child_at_the_last_instant():
    dtnu = dtnu_with(("b", "u", 0, 1))
    strategy = two_waits()
    del strategy.children[NONE].children[NONE]
    report = validate_strategy(dtnu, strategy)
    assert [d["u"] for d, _ in report.failures] == [3]
    assert "no child" in report.failures[0][1][0]


def test_reaction_that_breaks_a_constraint():
    """``c`` executed in reaction to ``u`` must stay within 2 of ``a``: fails for u > 2."""
    dtnu = dtnu_with(("b", "u", 0, 1), ("c", "a", 0, 2))
    strategy = two_waits(c_at=None)
    strategy.children[NONE].reactions = {"u": ("b", "c")}
    strategy.children[U].leaf_schedule["c"] = F(2)
    strategy.children[NONE].children[NONE].leaf_schedule["c"] = F(3)
    report = validate_strategy(dtnu, strategy, samples=0, max_failures=100)
    assert report.failures and all(2 < d["u"] <= 3 for d, _ in report.failures)
    assert any(d["u"] < 2 + F(1, 100) for d, _ in report.failures)
    strategy.children[NONE].reactions = {"u": ("b",)}
    strategy.children[NONE].schedule = ("c",)
    del strategy.children[NONE].children[NONE].leaf_schedule["c"]
    assert validate_strategy(dtnu, strategy).ok


def test_deterministic_by_seed():
    dtnu = dtnu_with(("b", "u", TINY, 1))
    first = validate_strategy(dtnu, two_waits(), seed=7)
    again = validate_strategy(dtnu, two_waits(), seed=7)
    assert first == again


def test_unbounded_durations_and_disjunctive_links():
    dtnu = DTNU(("a", "b"), ("u",), (Constraint((Conjunct("b", "u", F(0), F(0)),)),),
                (ContingencyLink("a", ((F(1), F(2)), (F(5), F(9))), "u"),))
    react = StrategyNode(start=F(0), schedule=("a",), end=F(10), reactions={"u": ("b",)},
                         children={U: StrategyNode(start=F(10))})
    assert validate_strategy(dtnu, react).ok
    lazy = StrategyNode(start=F(0), schedule=("a",), end=F(5), reactions={"u": ("b",)},
                        children={U: StrategyNode(start=F(5)),
                                  NONE: StrategyNode(start=F(5), leaf_schedule={"b": 5})})
    report = validate_strategy(dtnu, lazy, max_failures=1000)
    assert report.failures and all(5 < d["u"] <= 9 for d, _ in report.failures)


def test_dtn_and_never_activated_links():
    dtn = DTNU(("a", "b"), (), (Constraint((Conjunct("b", "a", F(1), F(1)),)),), ())
    assert validate_strategy(dtn, StrategyNode(start=F(0), leaf_schedule={"a": 0, "b": 1})).ok
    report = validate_strategy(dtn, StrategyNode(start=F(0), leaf_schedule={"a": 0, "b": 2}))
    assert report.checked == 1 and report.exhaustive and len(report.failures) == 1
    idle = validate_strategy(dtnu_with(), StrategyNode(start=F(0), leaf_schedule={"b": 1}))
    assert any("never occurred" in v for v in idle.failures[0][1])


# --- random DTNUs ---------------------------------------------------------------------

times = st.fractions(min_value=0, max_value=20, max_denominator=4)


@st.composite
def static_problems(draw):
    """Pairs ``(a_i, links, u_i)``, a fixed schedule, single-conjunct constraints."""
    pairs = draw(st.integers(1, 3))
    links, schedule = [], {}
    for i in range(pairs):
        bounds = sorted(draw(st.lists(times, min_size=2, max_size=4)))
        if len(bounds) % 2:
            bounds = bounds[:-1]
        intervals = tuple(zip(bounds[::2], bounds[1::2], strict=True))
        links.append(ContingencyLink(f"a{i}", intervals, f"u{i}"))
        schedule[f"a{i}"] = draw(times)
    names = [*schedule, *(lk.uncontrollable for lk in links)]
    constraints = []
    for _ in range(draw(st.integers(1, 3))):
        later = draw(st.sampled_from(names))
        earlier = draw(st.sampled_from([None, *[n for n in names if n != later]]))
        low = draw(st.fractions(min_value=-30, max_value=30, max_denominator=4))
        high = low + draw(st.fractions(min_value=0, max_value=20, max_denominator=4))
        constraints.append(Constraint((Conjunct(later, earlier, low, high),)))
    dtnu = DTNU(tuple(schedule), tuple(lk.uncontrollable for lk in links), tuple(constraints),
                tuple(links))
    return dtnu, schedule


def ranges(dtnu: DTNU, schedule: dict[str, Fraction], name: str | None):
    """Every interval of values ``name`` can take (a fixed time or ``a + interval``)."""
    if name is None:
        return [(F(0), F(0))]
    if name in schedule:
        return [(schedule[name], schedule[name])]
    link = dtnu.link_of[name]
    return [(schedule[link.activator] + x, schedule[link.activator] + y)
            for x, y in link.intervals]


def statically_valid(dtnu: DTNU, schedule: dict[str, Fraction]) -> bool:
    for constraint in dtnu.constraints:
        c = constraint.conjuncts[0]
        for low_later, high_later in ranges(dtnu, schedule, c.later):
            for low_earlier, high_earlier in ranges(dtnu, schedule, c.earlier):
                if low_later - high_earlier < c.lower or high_later - low_earlier > c.upper:
                    return False
    return True


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(static_problems())
def test_fixed_schedules_agree_with_interval_reasoning(problem):
    dtnu, schedule = problem
    strategy = StrategyNode(start=F(0), leaf_schedule=schedule)
    report = validate_strategy(dtnu, strategy, samples=10)
    assert report.ok == statically_valid(dtnu, schedule)
    for durations, violations in report.failures:
        assert execute(dtnu, strategy, durations).violations == violations


@settings(max_examples=120, deadline=None)
@given(times, times, times, st.fractions(min_value=-10, max_value=10, max_denominator=4),
       st.fractions(min_value=0, max_value=10, max_denominator=4))
def test_one_reactive_wait_agrees_with_case_analysis(x, y, w, low, width):
    """React to ``u`` during ``[0, w)``, else execute ``b`` at ``w``; ``b - u in [low, high]``."""
    x, y = min(x, y), max(x, y)
    high = low + width
    dtnu = DTNU(("a", "b"), ("u",), (Constraint((Conjunct("b", "u", low, high),)),),
                (ContingencyLink("a", ((x, y),), "u"),))
    strategy = StrategyNode(start=F(0), schedule=("a",), end=w, reactions={"u": ("b",)},
                            children={U: StrategyNode(start=w),
                                      NONE: StrategyNode(start=w, leaf_schedule={"b": w})})
    reacting_ok = x >= w or low <= 0 <= high
    waiting_ok = y < w or (low <= w - y and w - max(x, w) <= high)
    report = validate_strategy(dtnu, strategy, samples=5)
    assert report.ok == (reacting_ok and waiting_ok)


@settings(max_examples=60, deadline=None)
@given(times, st.fractions(min_value=0, max_value=5, max_denominator=8), times)
def test_missing_outcome_always_found(x, width, w):
    """A wait that drops the child for ``u`` having occurred fails iff that can happen."""
    y = x + width
    dtnu = DTNU(("a",), ("u",), (), (ContingencyLink("a", ((x, y),), "u"),))
    strategy = StrategyNode(start=F(0), schedule=("a",), end=w,
                            children={NONE: StrategyNode(start=w)})
    assert validate_strategy(dtnu, strategy, samples=0).ok == (x >= w)
