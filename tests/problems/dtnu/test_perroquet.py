"""The perroquet scenario (thesis §1.1.3, §6.3) and the strategy of Listing 6.1."""

from __future__ import annotations

from fractions import Fraction

import pytest

from maneuver.plugins.backends.temporal.time_values import INF
from maneuver.problems.dtnu.execution.controller import execute
from maneuver.problems.dtnu.execution.strategy_validator import validate_strategy
from maneuver.problems.dtnu.model import Conjunct, Constraint, ContingencyLink
from maneuver.problems.dtnu.scenarios import THESIS_PARAMETERS, perroquet
from maneuver.problems.dtnu.strategies.text import render_strategy
from maneuver.problems.dtnu.strategies.tree import StrategyNode

F = Fraction
U1, U2 = frozenset({"u1"}), frozenset({"u2"})
NONE: frozenset[str] = frozenset()


def wait(start, end, children, schedule=()) -> StrategyNode:
    return StrategyNode(start=F(start), end=F(end), schedule=tuple(schedule),
                        children=children)


def leaf(start, **times) -> StrategyNode:
    return StrategyNode(start=F(start), leaf_schedule={a: F(t) for a, t in times.items()})


def listing_6_1(boundaries: bool = True, a1_at=15) -> StrategyNode:
    """Listing 6.1, node by node (listing lines in comments).

    The listing reads a wait as the closed ``[t, t + Δt]`` of §6.2.3; under the
    half-open ``[start, end)`` of :mod:`strategy`, the PV starting at its very last
    instant (``u_i = a_i + D_max``) reaches the next node with nothing observed, so
    ``boundaries=True`` adds those children: they continue exactly as the listing's
    branch for that wait.
    """
    a1_at = F(a1_at)
    # lines 36-47: u1 observed in [25, 45): a2 at 65, then a3 at 115 or 135
    a3_at_135 = leaf(105, a3=135)
    after_u2_late = wait(95, 105, {U2: a3_at_135, **({NONE: a3_at_135} if boundaries else {})})
    a2_at_65 = wait(65, 75, {NONE: wait(75, 95, {NONE: after_u2_late,
                                                   U2: leaf(95, a3=115)})}, schedule=["a2"])
    u1_early = wait(45, 55, {NONE: wait(55, 65, {NONE: a2_at_65})})
    # lines 13-30: u1 observed in [45, 55): a2 at 85, then a3 at 135 or 155
    a3_at_155 = leaf(125, a3=155)
    after_u2_last = wait(115, 125, {U2: a3_at_155, **({NONE: a3_at_155} if boundaries else {})})
    a2_at_85 = wait(85, 95, {NONE: wait(95, 115, {NONE: after_u2_last,
                                                   U2: leaf(115, a3=135)})}, schedule=["a2"])
    before_a2 = wait(65, 85, {NONE: a2_at_85})
    u1_late = wait(55, 65, {NONE: before_a2})
    u1_at_55 = wait(55, 65, {U1: before_a2})
    wait_45 = wait(45, 55, {U1: u1_late, **({NONE: u1_at_55} if boundaries else {})})
    # lines 4-12: wait 5, wait 10, a1 at 15, wait 10, wait 20
    wait_25 = wait(25, 45, {NONE: wait_45, U1: u1_early})
    a1_node = wait(a1_at, 25, {NONE: wait_25}, schedule=["a1"])
    return wait(0, 5, {NONE: wait(5, a1_at, {NONE: a1_node})})


@pytest.fixture(scope="module")
def scenario():
    return perroquet(**THESIS_PARAMETERS)


def test_thesis_parameters_are_those_of_section_6_3():
    assert THESIS_PARAMETERS == {"pairs": 3, "delta": 10, "delta1": 25, "delta2": 65,
                                 "dmax": 40, "hmax": 40}


def test_equations_1_1_to_1_3(scenario):
    assert scenario.controllables == ("a1", "a2", "a3")
    assert scenario.uncontrollables == ("u1", "u2", "u3")
    before, after = (F(0), F(15)), (F(65), INF)
    assert [c.conjuncts for c in scenario.constraints] == [
        (Conjunct("a1", None, *before),),
        (Conjunct("a2", None, *before), Conjunct("a2", None, *after)),
        (Conjunct("a3", None, *before), Conjunct("a3", None, *after)),
        (Conjunct("a2", "u1", F(10), F(40)),),
        (Conjunct("a3", "u2", F(10), F(40)),),
    ]
    assert [(lk.activator, lk.intervals, lk.uncontrollable) for lk in scenario.links] == [
        (f"a{i}", ((F(10), F(40)),), f"u{i}") for i in (1, 2, 3)]
    assert all(isinstance(c, Constraint) and c.label for c in scenario.constraints)
    assert all(isinstance(lk, ContingencyLink) for lk in scenario.links)


def test_start_time_and_sizes():
    dtnu = perroquet(5, "1/2", 3, 7, 2, 4, start=100)
    assert len(dtnu.controllables) == len(dtnu.uncontrollables) == len(dtnu.links) == 5
    assert len(dtnu.constraints) == 5 + 4
    assert dtnu.constraints[0].conjuncts[0] == Conjunct("a1", None, F(100), F(205, 2))
    assert dtnu.constraints[1].conjuncts[1] == Conjunct("a2", None, F(107), INF)
    assert dtnu.links[4].intervals == ((F(1, 2), F(2)),)


@pytest.mark.parametrize("arguments", [
    (0, 10, 25, 65, 40, 40), (3, -1, 25, 65, 40, 40), (3, 10, 5, 65, 40, 40),
    (3, 10, 25, 20, 40, 40), (3, 10, 25, 65, 5, 40), (3, 10, 25, 65, 40, 5),
    (3, 10, 25, "inf", 40, 40),
])
def test_parameters_that_make_no_maneuver(arguments):
    with pytest.raises(ValueError, match="perroquet"):
        perroquet(*arguments)


def test_listing_6_1_validates(scenario):
    strategy = listing_6_1()
    a1_node = strategy.children[NONE].children[NONE]
    assert a1_node.schedule == ("a1",) and a1_node.start == 15
    report = validate_strategy(scenario, strategy)
    assert report.ok, report.failures[:3]
    assert report.exhaustive and report.checked > 100


def test_listing_6_1_runs_as_the_thesis_describes(scenario):
    fastest = execute(scenario, listing_6_1(), {"u1": 10, "u2": 10, "u3": 10})
    assert fastest.ok
    assert fastest.schedule == {"a1": 15, "u1": 25, "a2": 65, "u2": 75, "a3": 115, "u3": 125}
    slowest = execute(scenario, listing_6_1(), {"u1": 40, "u2": 40, "u3": 40})
    assert slowest.ok
    assert slowest.schedule == {"a1": 15, "u1": 55, "a2": 85, "u2": 125, "a3": 155, "u3": 195}


def test_closed_wait_reading_fails_only_at_the_last_instant(scenario):
    report = validate_strategy(scenario, listing_6_1(boundaries=False), max_failures=1000)
    assert not report.ok
    for durations, violations in report.failures:
        assert durations["u1"] == 40 or durations["u2"] == 40
        assert any("no child" in v for v in violations)


@pytest.mark.parametrize("a1_at", [F(15) - F(1, 1000), F(15) + F(1, 10**9)])
def test_a1_must_be_exactly_at_15(scenario, a1_at):
    report = validate_strategy(scenario, listing_6_1(a1_at=a1_at))
    assert not report.ok


def test_render_listing_6_1(scenario):
    text = render_strategy(listing_6_1(boundaries=False), scenario).splitlines()
    assert text[0] == "Wait 5 units at current time t = 0.00 with reactive strategy: {},"
    assert text[1] == " If these points occurred: []"
    assert text[2].strip() == "Wait 10 units at current time t = 5.00 with reactive strategy: {},"
    assert text[4].strip() == "Schedule [0] at current time t = 15.00,"
    assert text[5].strip() == "Wait 10 units at current time t = 15.00 with reactive strategy: {},"
    assert sum("If these points occurred: [3]" in line for line in text) == 2
    assert sum("Schedule [1] at current time" in line for line in text) == 2
    assert sum(line.strip() == "Problem solved" for line in text) == 4
    assert any(line.strip() == "Schedule 2 at given time: [155, 155]" for line in text)
    named = render_strategy(listing_6_1())
    assert "Schedule [a1] at current time t = 15.00," in named
    assert "Schedule a3 at given time: [115, 115]" in named


def leaves(node: StrategyNode, seen=None):
    seen = set() if seen is None else seen
    if id(node) in seen:
        return
    seen.add(id(node))
    if node.is_leaf:
        yield node
    for child in node.children.values():
        yield from leaves(child, seen)


@pytest.mark.parametrize("shift", [F(1, 1000), -F(1, 1000)])
def test_every_a3_is_tight_from_above(scenario, shift):
    """Each ``a3`` of Listing 6.1 sits exactly ``H_max`` after the earliest ``u2`` of its
    branch: later by any amount is unsound, earlier by a little is still sound."""
    for index in range(3):
        strategy = listing_6_1()
        target = sorted(leaves(strategy), key=lambda n: n.leaf_schedule["a3"])[index]
        target.leaf_schedule["a3"] += shift
        report = validate_strategy(scenario, strategy, samples=20)
        assert report.ok == (shift < 0), (index, report.failures[:1])


def test_wait_boundary_moved_earlier_is_caught(scenario):
    """Ending the wait at 45 a little early sends ``u1`` just before 45 to ``a2 = 85``."""
    strategy = listing_6_1()
    wait_25 = strategy.children[NONE].children[NONE].children[NONE]
    wait_25.end = F(45) - F(1, 1000)
    wait_25.children[NONE].start = wait_25.end
    wait_25.children[U1].start = wait_25.end
    report = validate_strategy(scenario, strategy, samples=20)
    assert not report.ok
    assert all(45 - F(1, 1000) <= 15 + d["u1"] < 45 for d, _ in report.failures)
