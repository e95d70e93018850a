"""Per-node remaining-cost bounds of the mandatory search tree (thesis §3.3.4, §3.3.5).

A node of the tree is ``(last, visited, cost, parent)`` (see
:mod:`maneuver.problems.itinerary.solvers.branch_and_bound`).  Both bounds depend
on a node only through ``(last, remaining set)``: they cache one vector per set,
indexed by ``last``, so a node's bound is one dictionary look-up.  The stack's bound
components (:mod:`maneuver.problems.itinerary.components.bounds`) build them once
per mission in ``prepare``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from maneuver.problems.itinerary.solvers.bounds import (
    FAST_MASK_BITS,
    mask_indices,
    minimum_spanning_tree_weight,
    pair_in_out_minimum,
    zeta_remaining,
)

__all__ = ["MinimumSpanningTreeNodeBound", "PerSetNodeBound", "ZetaNodeBound"]

Node = tuple[int, int, float, Any]

#: Cached bound vectors kept before a cache is cleared (bounds memory on large k).
_CACHE_LIMIT = 1 << 18


class PerSetNodeBound:
    """Shared caching: one vector of bounds per remaining set, indexed by ``last``.

    Subclasses implement ``remaining(node)`` and ``_vector(key)``; a third-party
    bound that depends on the node only through ``(last, visited)`` can reuse it.
    """

    def __init__(self, costs: np.ndarray) -> None:
        self.costs = np.asarray(costs, dtype=np.float64)
        self.k = costs.shape[0] - 2
        self.dest = self.k + 1
        self.full = (1 << self.k) - 1
        self.cache: dict[int, list[float]] = {}
        # int64 bit masks while they fit (k <= 62, the fast path); Python ints above.
        self.terminal_bits = (np.int64(1) << np.arange(self.k, dtype=np.int64)
                              if self.k <= FAST_MASK_BITS else None)

    def remaining_terminals(self, visited: int) -> np.ndarray:
        unvisited = (self.full ^ visited) & self.full
        if self.terminal_bits is None:
            return mask_indices(unvisited, self.k) + 1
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


class ZetaNodeBound(PerSetNodeBound):
    """``zeta`` of thesis §3.3.4, Eq. 3.11, per node.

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
        vector[terminals[:-1]] = 0.5 * (exits + entry_dest + _sum_of_others(pairs))
        return vector.tolist()


def _sum_of_others(values: np.ndarray) -> np.ndarray:
    """``sum(values) - values[i]`` for every ``i``, exact when some values are ``inf``
    (a terminal that cannot be entered and left within ``D``: no finite completion;
    ``inf - inf`` would give ``nan``, which prunes nothing)."""
    total = float(values.sum())
    if math.isfinite(total):  # the usual case: one subtraction
        return total - values
    finite = np.isfinite(values)
    finite_sum = float(values[finite].sum())
    infinite = int((~finite).sum())
    others = np.where(finite, finite_sum - np.where(finite, values, 0.0), finite_sum)
    others[(infinite - (~finite)) > 0] = np.inf
    return others


class MinimumSpanningTreeNodeBound(PerSetNodeBound):
    """The MST bound of the thesis' A* baseline (§3.3.5) per node.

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
