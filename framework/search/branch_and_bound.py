"""Depth-first branch and bound over a problem-defined tree (thesis §3.3.4).

The problem supplies the root, the ordered children of a node, the leaf test, the
cost accumulated so far and the solution a leaf stands for; the lower bound and the
initial incumbent are pluggable components.  The engine keeps the best leaf found,
cuts every node whose ``cost + remaining-cost bound`` cannot beat it, and stops
cleanly when the budget runs out (the incumbent is then returned unproven).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any, Generic, Protocol, TypeVar

from maneuver.budget import Deadline

NodeT = TypeVar("NodeT")

#: Relative tolerance under which a bound "cannot beat" the incumbent.
_TOLERANCE = 1e-9


class TreeProblem(Protocol[NodeT]):
    """What a problem must expose to be searched depth first."""

    def root(self) -> NodeT: ...

    def children(self, node: NodeT) -> Iterable[NodeT]:
        """Children in the order to explore them (most promising first)."""
        ...

    def is_leaf(self, node: NodeT) -> bool: ...

    def cost(self, node: NodeT) -> float:
        """Cost accumulated from the root to ``node`` (a leaf's is its objective)."""
        ...

    def solution(self, node: NodeT) -> Any:
        """The solution a leaf stands for."""
        ...


class RemainingCostBound(Protocol[NodeT]):
    """An admissible estimate of the cost still to pay below a node."""

    def remaining(self, node: NodeT) -> float: ...


@dataclass
class Incumbent:
    """Best known solution and its cost."""

    cost: float
    solution: Any
    source: str = "search"


@dataclass
class BranchAndBoundOutcome:
    """What the search proved, and what it cost."""

    incumbent: Incumbent | None
    complete: bool
    nodes: int
    pruned: int
    backtracks: int
    incumbent_updates: int


def _beatable_below(upper: float) -> float:
    """Costs at or above this value cannot improve on ``upper`` (``inf`` stays ``inf``)."""
    if upper == float("inf"):
        return upper
    return upper - _TOLERANCE * abs(upper)  # relative only: costs may be tiny


class _ZeroBound:
    def remaining(self, node: Any) -> float:
        return 0.0


class DepthFirstBranchAndBound(Generic[NodeT]):
    """Depth-first branch and bound.

    ``bound`` may be ``None`` (no pruning beyond the cost so far). The engine holds
    direct references to its components: no hook is called inside the loop.
    """

    def __init__(self, problem: TreeProblem[NodeT],
                 bound: RemainingCostBound[NodeT] | None = None) -> None:
        self.problem = problem
        self.bound = bound if bound is not None else _ZeroBound()

    def run(self, deadline: Deadline, incumbent: Incumbent | None = None,
            check_every: int = 256) -> BranchAndBoundOutcome:
        """Search until the tree is exhausted or the budget is spent."""
        problem, bound = self.problem, self.bound
        best = incumbent
        upper = best.cost if best is not None else float("inf")
        nodes = pruned = backtracks = updates = 0
        root = problem.root()
        stack: list[Iterator[NodeT]] = [iter((root,))]
        complete = True
        while stack:
            node = next(stack[-1], None)
            if node is None:
                stack.pop()
                backtracks += 1
                continue
            nodes += 1
            if nodes % check_every == 0 and (
                deadline.expired() or deadline.nodes_exhausted(nodes)
            ):
                complete = False
                break
            cost = problem.cost(node)
            if problem.is_leaf(node):
                if cost < _beatable_below(upper):
                    upper = cost
                    best = Incumbent(cost, problem.solution(node))
                    updates += 1
                continue
            if cost + bound.remaining(node) >= _beatable_below(upper):
                pruned += 1
                continue
            stack.append(iter(problem.children(node)))
        return BranchAndBoundOutcome(best, complete, nodes, pruned, max(0, backtracks - 1), updates)
