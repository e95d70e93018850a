"""The AND/OR engine (thesis Algorithms 4-5, §6.2.3.6) against brute-force evaluation."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from maneuver.budget import Budget, Deadline
from maneuver.search.and_or import (
    AndOrSearch,
    Expansion,
    Kind,
    SearchRecord,
    SearchTimeUp,
    Truth,
)

# A toy tree: ("leaf", True | False | None) | ("or" | "and", [children]) | ("pass", [child])
Tree = tuple[str, Any]


class ToyProblem:
    def __init__(self, tree: Tree, keyed: bool = False) -> None:
        self.tree = tree
        self.keyed = keyed
        self.expanded: list[Tree] = []

    def root(self) -> Tree:
        return self.tree

    def key(self, node: Tree) -> Any:
        return repr(node) if self.keyed else None

    def expand(self, node: Tree) -> Expansion[Tree]:
        self.expanded.append(node)
        kind, body = node
        if kind == "leaf":
            return Expansion(Kind.LEAF, "leaf", value=body)
        return Expansion({"or": Kind.OR, "and": Kind.AND, "pass": Kind.PASS}[kind], kind,
                         iter(body))


def brute(tree: Tree, visited: list[Tree] | None = None) -> bool:
    """Short-circuit evaluation; each node it reaches is appended to ``visited``."""
    if visited is not None:
        visited.append(tree)
    kind, body = tree
    if kind == "leaf":
        return bool(body)
    if kind == "and":
        return all(brute(c, visited) for c in body)
    return any(brute(c, visited) for c in body)


def meets_undecided(tree: Tree) -> bool:
    """Does short-circuit evaluation reach an undecided leaf?"""
    kind, body = tree
    if kind == "leaf":
        return body is None
    for child in body:
        if meets_undecided(child):
            return True
        if brute(child) == (kind != "and"):
            return False
    return False


leaves = st.builds(lambda v: ("leaf", v), st.sampled_from([True, False, True, False, None]))
trees = st.recursive(
    leaves,
    lambda inner: st.one_of(
        st.builds(lambda cs: ("or", cs), st.lists(inner, max_size=4)),
        st.builds(lambda cs: ("and", cs), st.lists(inner, max_size=4)),
        st.builds(lambda c: ("pass", [c]), inner),
    ),
    max_leaves=25,
)


def check_witness(record: SearchRecord[Tree]) -> None:
    """A true record's witnesses prove it: one true child for OR/PASS, all for AND."""
    proof = record.resolved()
    assert proof.truth is Truth.TRUE
    kind, body = proof.node
    assert brute(proof.node)
    if kind == "leaf":
        assert body is True
        return
    if kind == "and":
        assert [w.node for w in proof.witnesses] == list(body)
    else:
        assert len(proof.witnesses) == 1 and proof.witnesses[0].node in body
    for witness in proof.witnesses:
        check_witness(witness)


@settings(max_examples=300, deadline=None)
@given(trees, st.booleans())
def test_truth_matches_brute_force(tree: Tree, keyed: bool) -> None:
    outcome = AndOrSearch(ToyProblem(tree, keyed)).run(Deadline())
    expected = brute(tree)
    assert outcome.complete
    assert outcome.truth is (Truth.TRUE if expected else Truth.FALSE)
    if expected:
        check_witness(outcome.root)
        assert outcome.proven
    else:
        assert outcome.proven == (not meets_undecided(tree))


@settings(max_examples=100, deadline=None)
@given(trees)
def test_truth_checks_skip_children_once_parent_is_known(tree: Tree) -> None:
    problem = ToyProblem(tree)
    AndOrSearch(problem, memoize=False).run(Deadline())
    # Every expanded node is reached only through parents still unknown: replay the
    # short-circuit evaluation and compare the visit order.
    visited: list[Tree] = []
    brute(tree, visited)
    assert problem.expanded == visited


def test_children_are_generated_lazily() -> None:
    def never() -> Iterator[Tree]:
        raise AssertionError("explored after the parent's truth was known")
        yield ("leaf", True)

    class Lazy(ToyProblem):
        def expand(self, node: Tree) -> Expansion[Tree]:
            if node == ("root", None):
                def children() -> Iterator[Tree]:
                    yield ("leaf", True)
                    yield from never()
                return Expansion(Kind.OR, "or", children())
            return super().expand(node)

    outcome = AndOrSearch(Lazy(("root", None))).run(Deadline())
    assert outcome.truth is Truth.TRUE
    assert outcome.truth_check_cuts == 1


def test_budget_exhaustion_leaves_the_root_unknown() -> None:
    wide: Tree = ("and", [("or", [("leaf", False)] * 5 + [("leaf", True)])] * 20)
    outcome = AndOrSearch(ToyProblem(wide), memoize=False).run(Budget(node_limit=10).start())
    assert outcome.truth is Truth.UNKNOWN and not outcome.complete and not outcome.proven
    assert outcome.nodes <= 10


def test_counts_by_label_and_transpositions() -> None:
    shared: Tree = ("or", [("leaf", False), ("leaf", True)])
    tree: Tree = ("and", [shared, ("pass", [shared]), shared])
    outcome = AndOrSearch(ToyProblem(tree, keyed=True)).run(Deadline())
    assert outcome.truth is Truth.TRUE
    assert outcome.transposition_hits == 2
    assert outcome.nodes_by_label["or"] == 3 and outcome.nodes_by_label["pass"] == 1
    check_witness(outcome.root)


def test_empty_or_is_false_and_empty_and_is_true() -> None:
    assert AndOrSearch(ToyProblem(("or", []))).run(Deadline()).truth is Truth.FALSE
    assert AndOrSearch(ToyProblem(("and", []))).run(Deadline()).truth is Truth.TRUE


class _TimeUpAt(ToyProblem):
    """Raises SearchTimeUp when it expands the node ``at`` (mid-expansion time-out)."""

    def __init__(self, tree: Tree, at: Tree) -> None:
        super().__init__(tree)
        self.at = at

    def expand(self, node: Tree) -> Expansion[Tree]:
        if node == self.at:
            raise SearchTimeUp
        return super().expand(node)


def test_a_time_up_inside_an_expansion_leaves_the_root_unknown() -> None:
    slow = ("or", [("leaf", True)])
    # an OR whose only other child is false: cut short, it must not be called false
    tree = ("or", [("leaf", False), slow])
    outcome = AndOrSearch(_TimeUpAt(tree, slow)).run(Budget().start())
    assert outcome.truth is Truth.UNKNOWN and not outcome.complete
    root_only = AndOrSearch(_TimeUpAt(tree, tree)).run(Budget().start())
    assert root_only.truth is Truth.UNKNOWN and not root_only.complete


def test_a_root_proven_true_before_the_time_up_stays_true() -> None:
    slow = ("and", [("leaf", True)])
    tree = ("or", [("leaf", True), slow])
    outcome = AndOrSearch(_TimeUpAt(tree, slow)).run(Budget().start())
    assert outcome.truth is Truth.TRUE
