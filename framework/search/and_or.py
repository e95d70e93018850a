"""Depth-first AND/OR tree search with truth attributes (thesis §6.2.2, §6.2.3.4, §6.2.3.6).

The problem supplies a root and, for every node, an :class:`Expansion`: its logical
kind (OR, AND, PASS or LEAF), a label used only to count nodes by type, the
children generated lazily in the order to explore them, or the truth of a leaf.

Every node carries a truth attribute, ``UNKNOWN`` until set.  When a node gets one,
it is propagated upwards exactly as Algorithm 5:

- a PASS parent (the thesis' DTNU and WAIT nodes: exactly one child) takes it;
- an OR parent becomes true on a true child, false once all its children are false;
- an AND parent becomes false on a false child, true once all its children are true.

With lazily generated children "all children" is known when the generator is
exhausted; the engine then settles the node and propagates again.  The truth check
of §6.2.3.6 (Algorithm 4, line 2) is applied before each child is explored: a child
whose parent's truth is already known is not developed.

A leaf whose truth cannot be decided (``value=None``, e.g. a leaf solver that ran
out of time) counts as false for the search but makes a false answer unproven.
Optionally the problem gives a transposition key: a node whose key was already
settled takes that truth without being explored again, and the settled node
stands in for it in the witness tree.  The search runs within a
:class:`~maneuver.budget.Deadline` (time and node limits) and never raises on
exhaustion: the root is then left ``UNKNOWN``.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Iterator
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Generic, Protocol, TypeVar

from maneuver.budget import Deadline

NodeT = TypeVar("NodeT")


class SearchTimeUp(Exception):
    """Raised by a problem's ``expand`` or children iterator when the deadline passes
    in the middle of one expansion (a node whose children take seconds to build).

    The search then stops as it does when it sees the deadline between two nodes:
    the root's truth is ``UNKNOWN`` unless it was already proven ``TRUE``.  Nothing
    half-expanded is settled, so no verdict rests on a cut-short expansion.
    """


class Kind(Enum):
    """Logical role of a tree node."""

    OR = "or"
    AND = "and"
    PASS = "pass"
    LEAF = "leaf"


class Truth(Enum):
    """Truth attribute of a tree node (thesis §6.2.2.1)."""

    UNKNOWN = "unknown"
    TRUE = "true"
    FALSE = "false"


@dataclass
class Expansion(Generic[NodeT]):
    """How a node develops: its kind, label, children (lazy) or leaf truth."""

    kind: Kind
    label: str
    children: Iterable[NodeT] = ()
    value: bool | None = None
    payload: Any = None


class AndOrProblem(Protocol[NodeT]):
    """What a problem exposes to be searched."""

    def root(self) -> NodeT: ...

    def expand(self, node: NodeT) -> Expansion[NodeT]:
        """Kind, label and children (or leaf value) of ``node``."""
        ...

    def key(self, node: NodeT) -> Hashable | None:
        """Transposition key of ``node`` (``None``: never shared)."""
        ...


@dataclass(eq=False)
class SearchRecord(Generic[NodeT]):
    """One explored tree node and, once true, the children that prove it.

    ``witnesses`` holds the true child of a true OR/PASS node and every child of a
    true AND node, in exploration order; ``shared`` is the settled record a
    transposition hit stands for.
    """

    node: NodeT
    kind: Kind
    label: str
    parent: SearchRecord[NodeT] | None
    truth: Truth = Truth.UNKNOWN
    payload: Any = None
    witnesses: list[SearchRecord[NodeT]] = field(default_factory=list)
    shared: SearchRecord[NodeT] | None = None
    key: Hashable | None = None
    iterator: Iterator[NodeT] | None = None

    def resolved(self) -> SearchRecord[NodeT]:
        """The record that holds this node's proof (itself, or the one it shares)."""
        record = self
        while record.shared is not None:
            record = record.shared
        return record


@dataclass
class AndOrOutcome(Generic[NodeT]):
    """What the search established, and what it cost."""

    truth: Truth
    root: SearchRecord[NodeT]
    complete: bool
    nodes: int
    nodes_by_label: dict[str, int]
    leaves: int
    undecided_leaves: int
    transposition_hits: int
    truth_check_cuts: int

    @property
    def proven(self) -> bool:
        """True when the root's truth is established (a true root always is)."""
        if self.truth is Truth.TRUE:
            return True
        return self.truth is Truth.FALSE and self.complete and self.undecided_leaves == 0


class AndOrSearch(Generic[NodeT]):
    """Depth-first AND/OR search (thesis Algorithm 4) with truth propagation
    (Algorithm 5) and truth checks (§6.2.3.6).

    ``memoize`` turns the transposition table on; ``max_memo`` caps its size (the
    table is then simply not grown further).
    """

    def __init__(self, problem: AndOrProblem[NodeT], *, memoize: bool = True,
                 max_memo: int = 2_000_000) -> None:
        self.problem = problem
        self.memoize = memoize
        self.max_memo = max_memo

    def run(self, deadline: Deadline, check_every: int = 64) -> AndOrOutcome[NodeT]:
        """Explore until the root's truth is known or the budget is spent."""
        problem = self.problem
        memo: dict[Hashable, SearchRecord[NodeT]] = {}
        counts: dict[str, int] = {}
        stats = {"nodes": 0, "leaves": 0, "undecided": 0, "hits": 0, "cuts": 0}

        def settle(record: SearchRecord[NodeT], truth: Truth) -> None:
            record.truth = truth
            record.iterator = None
            if (self.memoize and record.key is not None and record.shared is None
                    and len(memo) < self.max_memo):
                memo.setdefault(record.key, record)
            propagate(record)

        def propagate(record: SearchRecord[NodeT]) -> None:
            """Algorithm 5, iteratively: climb while a parent's truth follows."""
            child = record
            while (parent := child.parent) is not None and parent.truth is Truth.UNKNOWN:
                beta = child.truth
                if parent.kind is Kind.PASS:
                    if beta is Truth.TRUE:
                        parent.witnesses = [child]
                elif parent.kind is Kind.OR:
                    if beta is not Truth.TRUE:
                        return  # all-false is settled when the children run out
                    parent.witnesses = [child]
                else:  # AND
                    if beta is Truth.TRUE:
                        parent.witnesses.append(child)
                        return  # all-true is settled when the children run out
                    parent.witnesses = []
                if parent.iterator is not None:
                    stats["cuts"] += 1  # truth check: remaining children stay unexplored
                parent.truth = beta
                parent.iterator = None
                if (self.memoize and parent.key is not None
                        and len(memo) < self.max_memo):
                    memo.setdefault(parent.key, parent)
                child = parent

        def open_node(node: NodeT, parent: SearchRecord[NodeT] | None) -> SearchRecord[NodeT]:
            stats["nodes"] += 1
            key = problem.key(node) if self.memoize else None
            if key is not None and (known := memo.get(key)) is not None:
                stats["hits"] += 1
                record = SearchRecord(node, known.kind, known.label, parent,
                                      shared=known, key=key)
                counts[known.label] = counts.get(known.label, 0) + 1
                record.truth = known.truth
                propagate(record)
                return record
            expansion = problem.expand(node)
            counts[expansion.label] = counts.get(expansion.label, 0) + 1
            record = SearchRecord(node, expansion.kind, expansion.label, parent,
                                  payload=expansion.payload, key=key)
            if expansion.kind is Kind.LEAF:
                stats["leaves"] += 1
                if expansion.value is None:
                    stats["undecided"] += 1
                settle(record, Truth.TRUE if expansion.value else Truth.FALSE)
            else:
                record.iterator = iter(expansion.children)
            return record

        root_node = problem.root()
        try:
            root = open_node(root_node, None)
        except SearchTimeUp:
            return _outcome(SearchRecord(root_node, Kind.PASS, "", None), False, stats, counts)
        stack = [root] if root.truth is Truth.UNKNOWN else []
        try:
            complete = self._explore(stack, open_node, settle, deadline, check_every, stats)
        except SearchTimeUp:
            complete = False
        return _outcome(root, complete, stats, counts)

    @staticmethod
    def _explore(stack: list[SearchRecord[NodeT]], open_node: Any, settle: Any,
                 deadline: Deadline, check_every: int, stats: dict[str, int]) -> bool:
        """The depth-first loop of :meth:`run`; False when the budget stopped it."""
        while stack:
            record = stack[-1]
            if record.truth is not Truth.UNKNOWN:
                stack.pop()
                continue
            assert record.iterator is not None
            child = next(record.iterator, _EXHAUSTED)
            if child is _EXHAUSTED:
                stack.pop()
                if record.kind is Kind.AND:
                    settle(record, Truth.TRUE)
                else:  # OR or PASS with every child false (or none at all)
                    record.witnesses = []
                    settle(record, Truth.FALSE)
                continue
            if deadline.nodes_exhausted(stats["nodes"]) or (
                    stats["nodes"] % check_every == 0 and deadline.expired()):
                return False
            opened = open_node(child, record)
            if opened.truth is Truth.UNKNOWN:
                stack.append(opened)
        return True


_EXHAUSTED: Any = object()


def _outcome(root: SearchRecord[NodeT], complete: bool, stats: dict[str, int],
             counts: dict[str, int]) -> AndOrOutcome[NodeT]:
    """The outcome of a finished or stopped search: a stopped one reports a root
    proven ``TRUE`` (its witness tree is complete) and ``UNKNOWN`` otherwise."""
    truth = root.truth if complete else (
        Truth.TRUE if root.truth is Truth.TRUE else Truth.UNKNOWN)
    return AndOrOutcome(truth, root, complete, stats["nodes"], counts, stats["leaves"],
                        stats["undecided"], stats["hits"], stats["cuts"])
