"""The controller agent of thesis §6.2.1.0.1 on hand-made strategies."""

from __future__ import annotations

from fractions import Fraction

import pytest

from maneuver.problems.dtnu.execution.controller import execute
from maneuver.problems.dtnu.model import DTNU, Conjunct, Constraint, ContingencyLink
from maneuver.problems.dtnu.strategies.tree import StrategyNode

F = Fraction
U: frozenset[str] = frozenset({"u"})
NONE: frozenset[str] = frozenset()


def link(activator: str, uncontrollable: str, *intervals: tuple[int, int]) -> ContingencyLink:
    return ContingencyLink(activator, tuple((F(x), F(y)) for x, y in intervals), uncontrollable)


def difference(later: str, earlier: str | None, lower, upper) -> Constraint:
    return Constraint((Conjunct(later, earlier, F(lower), F(upper)),))


def reacting_dtnu(low=0, high=2) -> DTNU:
    """``u`` occurs 1 to 3 after ``a``; ``b`` must follow ``u`` within [low, high]."""
    return DTNU(("a", "b"), ("u",), (difference("b", "u", low, high),),
                (link("a", "u", (1, 3)),))


def reacting_strategy(end=10) -> StrategyNode:
    """Execute ``a`` at 0, wait ``[0, end)`` executing ``b`` as soon as ``u`` occurs."""
    return StrategyNode(start=F(0), schedule=("a",), end=F(end), reactions={"u": ("b",)},
                        children={U: StrategyNode(start=F(end), leaf_schedule={})})


def test_reaction_executes_at_the_occurrence_instant():
    execution = execute(reacting_dtnu(), reacting_strategy(), {"u": F(5, 2)})
    assert execution.ok
    assert execution.schedule == {"a": 0, "u": F(5, 2), "b": F(5, 2)}
    assert [step.occurred for step in execution.path] == [U, NONE]
    assert execution.path[0].executed == (("a", 0), ("b", F(5, 2)))


def test_occurrence_at_the_end_of_a_wait_belongs_to_the_next_node():
    strategy = reacting_strategy(end=3)
    execution = execute(reacting_dtnu(), strategy, {"u": 3})
    assert not execution.ok
    assert "no child for that outcome" in execution.violations[0]
    strategy.children[NONE] = StrategyNode(start=F(3), end=F(4), reactions={"u": ("b",)},
                                           children={U: StrategyNode(start=F(4))})
    execution = execute(reacting_dtnu(), strategy, {"u": 3})
    assert execution.ok, execution.violations
    assert [step.occurred for step in execution.path] == [NONE, U, NONE]


def test_missing_child_is_reported_not_raised():
    strategy = StrategyNode(start=F(0), schedule=("a",), end=F(10),
                            children={NONE: StrategyNode(start=F(10), leaf_schedule={"b": 10})})
    execution = execute(reacting_dtnu(), strategy, {"u": 1})
    assert any("no child" in v and "['u']" in v for v in execution.violations)
    assert any("'b' was never executed" in v for v in execution.violations)


def test_constraint_checked_exactly():
    dtnu = reacting_dtnu(low=0, high=F(1, 10**9))
    leaf = StrategyNode(start=F(3), leaf_schedule={"b": 3})
    strategy = StrategyNode(start=F(0), schedule=("a",), end=F(3), children={U: leaf, NONE: leaf})
    assert execute(dtnu, strategy, {"u": 3}).ok
    assert execute(dtnu, strategy, {"u": 3 - F(1, 10**9)}).ok
    off = execute(dtnu, strategy, {"u": 3 - F(2, 10**9)})
    assert len(off.violations) == 1 and "b - u in [0, 1/1000000000]" in off.violations[0]


def test_controllable_executed_twice_and_never():
    strategy = StrategyNode(start=F(0), schedule=("a",), end=F(10), reactions={"u": ("a",)},
                            children={U: StrategyNode(start=F(10))})
    violations = execute(reacting_dtnu(), strategy, {"u": 2}).violations
    assert any("'a' executed twice" in v for v in violations)
    assert any("'b' was never executed" in v for v in violations)


def test_unknown_and_uncontrollable_names_are_refused():
    strategy = StrategyNode(start=F(0), schedule=("a", "u", "zz"), end=F(10),
                            reactions={"u": ("b",)}, children={U: StrategyNode(start=F(10))})
    violations = execute(reacting_dtnu(), strategy, {"u": 2}).violations
    assert any("'u'" in v and "uncontrollable" in v for v in violations)
    assert any("'zz'" in v and "not a timepoint" in v for v in violations)


@pytest.mark.parametrize("durations, message", [
    ({"u": 4}, "outside"), ({"u": F(1, 2)}, "outside"), ({"v": 1}, "not an uncontrollable"),
    ({"u": "inf"}, "finite"), ({}, "no duration"),
])
def test_bad_durations_raise(durations, message):
    with pytest.raises(ValueError, match=message):
        execute(reacting_dtnu(), reacting_strategy(), durations)


def test_disjunctive_link_accepts_only_its_intervals():
    dtnu = DTNU(("a",), ("u",), (), (link("a", "u", (1, 2), (5, 6)),))
    strategy = StrategyNode(start=F(0), schedule=("a",))
    assert execute(dtnu, strategy, {"u": 2}).ok
    assert execute(dtnu, strategy, {"u": 5}).ok
    with pytest.raises(ValueError):
        execute(dtnu, strategy, {"u": 3})


def test_reactions_cascade_within_one_wait():
    """A reaction activates a link whose uncontrollable occurs in the same wait."""
    dtnu = DTNU(("a", "b", "c"), ("u", "v"),
                (difference("c", "v", 0, 0), difference("c", None, 0, 5)),
                (link("a", "u", (1, 2)), link("b", "v", (0, 1))))
    strategy = StrategyNode(start=F(0), schedule=("a",), end=F(5),
                            reactions={"u": ("b",), "v": ("c",)},
                            children={frozenset({"u", "v"}): StrategyNode(start=F(5))})
    execution = execute(dtnu, strategy, {"u": 2, "v": 0})
    assert execution.ok, execution.violations
    assert execution.schedule == {"a": 0, "u": 2, "b": 2, "v": 2, "c": 2}
    late = execute(dtnu, strategy, {"u": 2, "v": 1})
    assert late.ok and late.schedule["c"] == 3


def test_reaction_that_breaks_a_constraint():
    dtnu = DTNU(("a", "b"), ("u",), (difference("b", "u", 1, 2),), (link("a", "u", (1, 3)),))
    execution = execute(dtnu, reacting_strategy(), {"u": 2})
    assert len(execution.violations) == 1 and "b - u in [1, 2]" in execution.violations[0]


def test_leaf_lets_pending_uncontrollables_occur_and_checks_links():
    dtnu = DTNU(("a",), ("u",), (difference("u", None, 12, 13),), (link("a", "u", (1, 3)),))
    leaf = StrategyNode(start=F(0), leaf_schedule={"a": 10})
    assert execute(dtnu, leaf, {"u": 2}).schedule == {"a": 10, "u": 12}
    assert execute(dtnu, leaf, {"u": 3}).ok
    assert "u in [12, 13]" in execute(dtnu, leaf, {"u": 1}).violations[0]


def test_structural_violations():
    dtnu = DTNU(("a",), (), (), ())
    past = StrategyNode(start=F(5), leaf_schedule={"a": 4})
    assert "in the past" in execute(dtnu, past, {}).violations[0]
    gap = StrategyNode(start=F(0), end=F(2), children={NONE: StrategyNode(start=F(3),
                                                                          schedule=("a",))})
    assert "waits must chain" in execute(dtnu, gap, {}).violations[0]
    backwards = StrategyNode(start=F(2), end=F(1))
    violations = execute(dtnu, backwards, {}).violations
    assert "before it starts" in violations[0] and "never executed" in violations[1]
    never = StrategyNode(start=F(0))
    assert execute(dtnu, never, {}).violations == ["controllable 'a' was never executed"]
