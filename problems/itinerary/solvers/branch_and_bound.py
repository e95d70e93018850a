"""The mandatory search tree of thesis §3.3.4, searched by the generic B&B engine.

The root is the start terminal, every inner node a mandatory terminal, every leaf
the destination; a root-to-leaf path is a visit order and its cost the sum of the
terminal costs along it.  Children are explored nearest first (by
``C[current, child]``), or, given ``child_ranks`` (a static rank per terminal, e.g.
its position in a GCN's order), by rank first and nearest among equal ranks: the
guide steers which subtree is searched first, never what is pruned, so optimality is
unchanged (the thesis keeps the GCN out of the tree, §3.3.4: one ranking per mission).
The bound is pluggable: any per-node bound (``zeta`` of
Eq. 3.11 and the MST bound of §3.3.5 live in
:mod:`~maneuver.problems.itinerary.solvers.node_bounds`) or none; the initial
incumbent too (``None`` is the thesis' plain B&B with ``+inf``; a heuristic or GCN
order tightens it, §3.3.4).

A node is the tuple ``(last, visited, cost, parent)``: ``visited`` a bitmask of the
mandatory terminals on the path (bit ``t - 1`` for terminal ``t``), ``parent`` the
parent node (the order is read back only at leaves).  Both bounds depend on the
node only through ``(last, remaining set)``; they cache one vector per set, indexed
by ``last``, so a node's bound is one dictionary look-up.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from maneuver.budget import Deadline
from maneuver.problems.itinerary.paths.terminals import OrderSolution, order_cost
from maneuver.problems.itinerary.solvers.bounds import zeta_remaining
from maneuver.problems.itinerary.solvers.heuristics import nearest_neighbour_order
from maneuver.search.branch_and_bound import (
    DepthFirstBranchAndBound,
    Incumbent,
    RemainingCostBound,
)

__all__ = ["MandatoryOrderTree", "Node", "solve_branch_and_bound"]

Node = tuple[int, int, float, Any]


class MandatoryOrderTree:
    """The mandatory search tree (thesis §3.3.4) as a ``TreeProblem``.

    With ``dominance`` on, a node ``(last, visited)`` is cut when another node with
    the same ``(last, visited)`` and a cost no higher was generated before: both
    have the same completions, so the cheaper one's subtree holds everything the
    other's could (it is explored, or cut by a bound that cuts the other too).
    Optimality is kept; ``dominance_pruned`` counts the cuts.
    """

    def __init__(self, costs: np.ndarray, dominance: bool = False,
                 child_ranks: Sequence[float] | None = None) -> None:
        self.k = costs.shape[0] - 2
        self.dest = self.k + 1
        self.full = (1 << self.k) - 1
        self.rows: list[list[float]] = np.asarray(costs, dtype=np.float64).tolist()
        # terminals 1..k by increasing cost from each terminal (by rank first when
        # ranks are given): the children order.
        self.nearest: list[list[int]] = [
            [int(t) + 1 for t in _child_order(costs[source, 1:self.dest], child_ranks)]
            for source in range(self.k + 1)
        ]
        self.dominance = dominance
        self.best_cost_of: dict[int, float] = {}
        # dominance key (visited << shift) | last: ``last`` needs up to k + 1 < 2**shift
        self.shift = max(8, (self.k + 1).bit_length())
        self.dominance_pruned = 0

    def root(self) -> Node:
        return (0, 0, 0.0, None)

    def children(self, node: Node) -> list[Node]:
        last, visited, cost, _ = node
        row = self.rows[last]
        if visited == self.full:
            return [] if last == self.dest else [(self.dest, visited, cost + row[self.dest], node)]
        kids = [(child, visited | (1 << (child - 1)), cost + row[child], node)
                for child in self.nearest[last] if not visited >> (child - 1) & 1]
        if not self.dominance:
            return kids
        kept = []
        best_cost_of = self.best_cost_of
        shift = self.shift
        for kid in kids:
            key = (kid[1] << shift) | kid[0]
            known = best_cost_of.get(key)
            if known is not None and kid[2] >= known:
                self.dominance_pruned += 1
                continue
            best_cost_of[key] = kid[2]
            kept.append(kid)
        return kept

    def is_leaf(self, node: Node) -> bool:
        return node[0] == self.dest

    def cost(self, node: Node) -> float:
        return node[2]

    def solution(self, node: Node) -> tuple[int, ...]:
        order = []
        node = node[3]
        while node is not None and node[0] != 0:
            order.append(node[0])
            node = node[3]
        return tuple(reversed(order))


def _child_order(row: np.ndarray, child_ranks: Sequence[float] | None) -> np.ndarray:
    """Positions ``0..k-1`` of terminals ``1..k``: nearest first, or by rank then nearest."""
    if child_ranks is None:
        return np.argsort(row, kind="stable")
    ranks = np.asarray(child_ranks, dtype=np.float64)
    if ranks.shape != row.shape:
        raise ValueError(f"child_ranks needs one rank per mandatory terminal ({row.size}), "
                         f"got shape {ranks.shape}")
    return np.lexsort((row, ranks))


def _as_incumbent(costs: np.ndarray, incumbent: OrderSolution | None) -> Incumbent | None:
    """The seed as an engine incumbent (``None``: the thesis' ``+inf``)."""
    if incumbent is None:
        return None
    order = tuple(int(t) for t in incumbent.order)
    return Incumbent(order_cost(costs, order), order, source="initial")


def solve_branch_and_bound(costs: np.ndarray, deadline: Deadline,
                           incumbent: OrderSolution | None = None,
                           bound: RemainingCostBound[Node] | None = None,
                           dominance: bool = False,
                           child_ranks: Sequence[float] | None = None) -> OrderSolution:
    """Optimal visit order by depth-first B&B on the mandatory search tree (§3.3.4).

    ``incumbent`` seeds the upper bound (``None`` = ``+inf``, the thesis' plain
    B&B); its cost is recomputed from its order.  ``bound`` is a per-node bound
    (what a bound component's ``prepare`` returns; ``None`` cuts on the cost so far
    only).  On budget exhaustion the best order known is returned unproven, with the
    root bound as ``bound`` (the nearest-neighbour order when no leaf was reached and
    no incumbent given).  ``child_ranks`` (one per terminal ``1..k``, lower first)
    reorders the children (see the module docstring); the answer stays optimal.
    """
    started = time.perf_counter()
    tree = MandatoryOrderTree(costs, dominance=dominance, child_ranks=child_ranks)
    outcome = DepthFirstBranchAndBound(tree, bound).run(
        deadline, _as_incumbent(costs, incumbent))
    stats: dict[str, Any] = {
        "nodes": outcome.nodes, "pruned": outcome.pruned, "backtracks": outcome.backtracks,
        "incumbent_updates": outcome.incumbent_updates,
        "dominance_pruned": tree.dominance_pruned, "seconds": time.perf_counter() - started,
        "children": "nearest" if child_ranks is None else "ranked",
    }
    best = outcome.incumbent
    if best is None or best.solution is None:  # budget ran out before any leaf, no seed
        order: Sequence[int] = nearest_neighbour_order(costs)
        cost = order_cost(costs, order)
    else:
        order, cost = tuple(best.solution), float(best.cost)
    if outcome.complete:
        return OrderSolution(tuple(order), cost, True, cost, stats)
    root_bound = zeta_remaining(costs, 0, np.arange(1, costs.shape[0] - 1))
    return OrderSolution(tuple(order), cost, False, min(root_bound, cost), stats)
