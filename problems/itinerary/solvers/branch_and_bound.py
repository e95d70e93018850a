"""The mandatory search tree of thesis §3.3.4, searched by the generic B&B engine.

The root is the start terminal, every inner node a mandatory terminal, every leaf
the destination; a root-to-leaf path is a visit order and its cost the sum of the
terminal costs along it.  Children are explored nearest first (by
``C[current, child]``).  The bound is pluggable: ``zeta`` (Eq. 3.11), the MST
bound of the A* baseline (§3.3.5) or none; the initial incumbent too (``None`` is
the thesis' plain B&B with ``+inf``; a heuristic or GCN order tightens it, §3.3.4).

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
from maneuver.problems.itinerary.solvers.bounds import (
    minimum_spanning_tree_weight,
    pair_in_out_minimum,
    zeta_remaining,
)
from maneuver.problems.itinerary.solvers.heuristics import nearest_neighbour_order
from maneuver.problems.itinerary.terminals import OrderSolution, order_cost
from maneuver.search.branch_and_bound import DepthFirstBranchAndBound, Incumbent

__all__ = [
    "BOUNDS",
    "MandatoryOrderTree",
    "MinimumSpanningTreeBound",
    "ZetaBound",
    "solve_branch_and_bound",
]

Node = tuple[int, int, float, Any]

#: Cached bound vectors kept before a cache is cleared (bounds memory on large k).
_CACHE_LIMIT = 1 << 18


class MandatoryOrderTree:
    """The mandatory search tree (thesis §3.3.4) as a ``TreeProblem``.

    With ``dominance`` on, a node ``(last, visited)`` is cut when another node with
    the same ``(last, visited)`` and a cost no higher was generated before: both
    have the same completions, so the cheaper one's subtree holds everything the
    other's could (it is explored, or cut by a bound that cuts the other too).
    Optimality is kept; ``dominance_pruned`` counts the cuts.
    """

    def __init__(self, costs: np.ndarray, dominance: bool = False) -> None:
        self.k = costs.shape[0] - 2
        self.dest = self.k + 1
        self.full = (1 << self.k) - 1
        self.rows: list[list[float]] = np.asarray(costs, dtype=np.float64).tolist()
        # terminals 1..k by increasing cost from each terminal: children order.
        self.nearest: list[list[int]] = [
            [int(t) + 1 for t in np.argsort(costs[source, 1:self.dest], kind="stable")]
            for source in range(self.k + 1)
        ]
        self.dominance = dominance
        self.best_cost_of: dict[int, float] = {}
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
        for kid in kids:
            key = (kid[1] << 8) | kid[0]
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


class _PerSetBound:
    """Shared caching: one vector of bounds per remaining set, indexed by ``last``."""

    def __init__(self, costs: np.ndarray) -> None:
        self.costs = np.asarray(costs, dtype=np.float64)
        self.k = costs.shape[0] - 2
        self.dest = self.k + 1
        self.full = (1 << self.k) - 1
        self.cache: dict[int, list[float]] = {}
        self.terminal_bits = np.int64(1) << np.arange(self.k, dtype=np.int64)

    def remaining_terminals(self, visited: int) -> np.ndarray:
        unvisited = (self.full ^ visited) & self.full
        return np.flatnonzero((unvisited & self.terminal_bits) != 0) + 1

    def _vector(self, key: int) -> list[float]:
        raise NotImplementedError

    def lookup(self, key: int, last: int) -> float:
        vector = self.cache.get(key)
        if vector is None:
            if len(self.cache) >= _CACHE_LIMIT:
                self.cache.clear()
            vector = self.cache[key] = self._vector(key)
        return vector[last]


class ZetaBound(_PerSetBound):
    """``zeta`` of thesis §3.3.4, Eq. 3.11, as a ``RemainingCostBound``.

    For a node standing on ``v`` with remaining set ``R``, ``D = {v} ∪ R ∪ {dest}``
    is the set of terminals *not visited before v*; it is shared by all siblings,
    so one vectorized pass over ``D`` prices every possible ``v`` at once:
    ``zeta(v) = (min_out(v) + min_in(dest) + Σ_{x ∈ D \\ {dest}} pair(x) - pair(v)) / 2``.
    """

    def remaining(self, node: Node) -> float:
        last, visited = node[0], node[1]
        if last == 0:
            return zeta_remaining(self.costs, 0, self.remaining_terminals(0))
        return self.lookup(visited ^ (1 << (last - 1)), last)

    def _vector(self, key: int) -> list[float]:
        terminals = np.concatenate((self.remaining_terminals(key), [self.dest]))
        sub = self.costs[np.ix_(terminals, terminals)]
        np.fill_diagonal(sub, np.inf)
        exits = sub.min(axis=1)[:-1]
        entry_dest = float(sub[:-1, -1].min())
        vector = np.zeros(self.k + 2)
        if terminals.size == 2:  # only v and dest: the bound is C[v, dest]
            vector[terminals[0]] = sub[0, 1]
            return vector.tolist()
        pairs = pair_in_out_minimum(sub)[:-1]
        vector[terminals[:-1]] = 0.5 * (exits + entry_dest + pairs.sum() - pairs)
        return vector.tolist()


class MinimumSpanningTreeBound(_PerSetBound):
    """The MST bound of the thesis' A* baseline (§3.3.5) as a ``RemainingCostBound``.

    ``MST(R)`` on ``min(C, C.T)`` + cheapest arc ``v -> R`` + cheapest ``R -> dest``;
    the vector over all ``v`` is cached per visited set.
    """

    def remaining(self, node: Node) -> float:
        last, visited = node[0], node[1]
        if last == self.dest:
            return 0.0
        return self.lookup(visited, last)

    def _vector(self, key: int) -> list[float]:
        remaining = self.remaining_terminals(key)
        if remaining.size == 0:
            return self.costs[:, self.dest].tolist()
        block = self.costs[np.ix_(remaining, remaining)]
        tree = minimum_spanning_tree_weight(np.minimum(block, block.T))
        into = self.costs[:, remaining].min(axis=1)
        out_of = float(self.costs[remaining, self.dest].min())
        return (tree + into + out_of).tolist()


#: Bound name -> factory; ``"none"`` cuts on the cost so far only.
BOUNDS = {"zeta": ZetaBound, "mst": MinimumSpanningTreeBound, "none": None}


def _as_incumbent(costs: np.ndarray, incumbent: OrderSolution | None) -> Incumbent | None:
    """The seed as an engine incumbent (``None``: the thesis' ``+inf``)."""
    if incumbent is None:
        return None
    order = tuple(int(t) for t in incumbent.order)
    return Incumbent(order_cost(costs, order), order, source="initial")


class ComponentBound:
    """Adapts any bound component with ``remaining(costs, current, remaining)`` (a
    third-party ``BoundSpec``) to the engine's ``RemainingCostBound``."""

    def __init__(self, costs: np.ndarray, tree: MandatoryOrderTree, component: Any) -> None:
        self.costs = costs
        self.tree = tree
        self.component = component

    def remaining(self, node: Node) -> float:
        last, visited = node[0], node[1]
        if last == self.tree.dest:
            return 0.0
        return float(self.component.remaining(self.costs, last,
                                              self.tree.remaining_terminals(visited)))


def solve_branch_and_bound(costs: np.ndarray, deadline: Deadline,
                           incumbent: OrderSolution | None = None, bound: Any = "zeta",
                           dominance: bool = False) -> OrderSolution:
    """Optimal visit order by depth-first B&B on the mandatory search tree (§3.3.4).

    ``incumbent`` seeds the upper bound (``None`` = ``+inf``, the thesis' plain
    B&B); its cost is recomputed from its order.  ``bound`` names a built-in bound
    or is a bound component with ``remaining(costs, current, remaining)``.  On budget
    exhaustion the best order known is returned unproven, with the root bound as ``bound`` (the
    nearest-neighbour order when no leaf was reached and no incumbent given).
    """
    started = time.perf_counter()
    tree = MandatoryOrderTree(costs, dominance=dominance)
    if isinstance(bound, str):
        if bound not in BOUNDS:
            raise ValueError(f"unknown bound {bound!r}; known: {sorted(BOUNDS)}")
        factory = BOUNDS[bound]
        component = factory(costs) if factory is not None else None
        bound_name = bound
    else:
        component = ComponentBound(costs, tree, bound)
        bound_name = getattr(bound, "name", type(bound).__name__)
    outcome = DepthFirstBranchAndBound(tree, component).run(
        deadline, _as_incumbent(costs, incumbent))
    stats: dict[str, Any] = {
        "nodes": outcome.nodes, "pruned": outcome.pruned, "backtracks": outcome.backtracks,
        "incumbent_updates": outcome.incumbent_updates, "bound_name": bound_name,
        "dominance_pruned": tree.dominance_pruned, "seconds": time.perf_counter() - started,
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
