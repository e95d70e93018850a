"""Admissible lower bounds on the cost still to pay in an ordering sub-problem.

A sub-problem ``(current, dest, R)`` asks for the cheapest terminal sequence
``current -> r_1 -> ... -> r_m -> dest`` through every ``r`` in ``R`` (thesis
§3.3.4).  Both bounds here never exceed its optimum, for any finite cost matrix
with a zero diagonal: symmetric or not, metric or not, with zero costs or not.

* :func:`zeta_remaining` is the bound ``zeta`` of the mandatory search tree
  (thesis §3.3.4, Eq. 3.11), generalized to directed costs.
* :func:`mst_remaining` is the minimum-spanning-tree heuristic of the thesis' A*
  baseline (thesis §3.3.5).

Both are vectorized over the terminals of ``D = {current} ∪ R ∪ {dest}``; the
search engines that call them in a loop cache the per-set work themselves.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "FAST_MASK_BITS",
    "instant_lower_bound",
    "mask_indices",
    "minimum_spanning_tree_weight",
    "mst_remaining",
    "pair_in_out_minimum",
    "zeta_remaining",
]

#: Up to this many mandatory terminals, bit masks fit an ``int64`` array (fast path);
#: above it, masks stay Python integers and are unpacked byte-wise.
FAST_MASK_BITS = 62


def mask_indices(mask: int, size: int) -> np.ndarray:
    """Indices of the set bits of the non-negative integer ``mask`` below ``size``
    (any size: a Python int, unpacked through its bytes, no fixed-width overflow)."""
    raw = np.frombuffer(mask.to_bytes((size + 7) // 8, "little"), dtype=np.uint8)
    return np.flatnonzero(np.unpackbits(raw, bitorder="little")[:size])


def pair_in_out_minimum(sub: np.ndarray) -> np.ndarray:
    """For every terminal ``x`` of ``sub``: ``min C[u, x] + C[x, w]`` over ``u != w``.

    ``sub`` is a square cost block with ``inf`` on its diagonal.  This is the
    cheapest way to enter and leave ``x`` from two *different* terminals; on a
    symmetric block it equals ``min_1(x) + min_2(x)`` of Eq. 3.11.  Needs at least
    three terminals (two candidates besides ``x``).
    """
    order_in = np.argpartition(sub, 1, axis=0)[:2, :]  # two cheapest entries into each x
    order_out = np.argpartition(sub, 1, axis=1)[:, :2]  # two cheapest exits from each x
    columns = np.arange(sub.shape[0])
    in1 = sub[order_in[0], columns]
    in2 = sub[order_in[1], columns]
    out1 = sub[columns, order_out[:, 0]]
    out2 = sub[columns, order_out[:, 1]]
    distinct = order_in[0] != order_out[:, 0]
    return np.where(distinct, in1 + out1, np.minimum(in1 + out2, in2 + out1))


def zeta_remaining(costs: np.ndarray, current: int, remaining: np.ndarray) -> float:
    """The bound ``zeta`` on the cost from ``current`` through ``remaining`` to dest.

    Thesis §3.3.4, Eq. 3.11, with ``D = {current} ∪ R ∪ {dest}`` and minima taken
    over ``D \\ {x}``.  The thesis states it on undirected costs; on a directed
    matrix ``current`` contributes its cheapest exit, ``dest`` its cheapest entry
    and each ``r`` its cheapest entry-plus-exit through two different terminals
    (:func:`pair_in_out_minimum`), which is exactly ``min_1 + min_2`` when ``C`` is
    symmetric, so on undirected costs this *is* Eq. 3.11.

    Admissible: an optimal completion uses one arc out of ``current``, one into
    ``dest`` and, for each ``r``, one arc in from and one out to two distinct
    terminals of ``D``; summing each arc once at its tail and once at its head
    counts it twice, so ``2 * cost >= min_out(current) + min_in(dest) + Σ_r pair(r)``.

    With ``R`` empty the bound is exactly ``C[current, dest]``; ``start == dest``
    (``C[0, k + 1] = 0``) needs no special case since every term stays a minimum
    over arcs the completion could use.
    """
    dest = costs.shape[0] - 1
    remaining = np.asarray(remaining, dtype=np.intp)
    if remaining.size == 0:
        return float(costs[current, dest])
    terminals = np.concatenate(([current], remaining, [dest]))
    sub = costs[np.ix_(terminals, terminals)].astype(np.float64, copy=True)
    np.fill_diagonal(sub, np.inf)
    exit_current = sub[0].min()
    entry_dest = sub[:, -1].min()
    pairs = pair_in_out_minimum(sub)[1:-1]
    return float(0.5 * (exit_current + entry_dest + pairs.sum()))


def minimum_spanning_tree_weight(weights: np.ndarray) -> float:
    """Weight of a minimum spanning tree of a complete undirected graph (Prim, O(n²)).

    ``weights`` is a symmetric square matrix; zero weights are real edges (scipy's
    ``csgraph`` would drop them as "no edge", hence this small Prim in numpy).
    """
    size = weights.shape[0]
    if size <= 1:
        return 0.0
    in_tree = np.zeros(size, dtype=bool)
    in_tree[0] = True
    best = weights[0].astype(np.float64, copy=True)
    best[0] = np.inf
    total = 0.0
    for _ in range(size - 1):
        nearest = int(np.argmin(best))
        total += float(best[nearest])
        in_tree[nearest] = True
        best = np.minimum(best, weights[nearest])
        best[in_tree] = np.inf
    return total


def mst_remaining(costs: np.ndarray, current: int, remaining: np.ndarray) -> float:
    """The minimum-spanning-tree bound of the thesis' A* baseline (thesis §3.3.5).

    Weight of a minimum spanning tree over ``R`` on the symmetrized closure
    ``min(C, C.T)``, plus the cheapest arc from ``current`` into ``R``, plus the
    cheapest arc from ``R`` to dest.  Admissible: the completion's arcs between
    consecutive ``r`` form a spanning path of ``R`` (no lighter than the tree under
    ``min(C, C.T)``), and its first and last arcs are no lighter than those minima.
    ``R`` empty gives exactly ``C[current, dest]``.
    """
    dest = costs.shape[0] - 1
    remaining = np.asarray(remaining, dtype=np.intp)
    if remaining.size == 0:
        return float(costs[current, dest])
    block = costs[np.ix_(remaining, remaining)]
    tree = minimum_spanning_tree_weight(np.minimum(block, block.T))
    return float(tree + costs[current, remaining].min() + costs[remaining, dest].min())


def instant_lower_bound(costs: np.ndarray) -> float:
    """A lower bound on the whole instance in ``O(k²)``: the larger of ``zeta`` and the
    spanning-tree bound from the start through every mandatory terminal.

    What an anytime solver reports before its first LP round has finished (the cut
    LP of the closure MILP is much tighter, §4.3): never ``-inf`` once the terminal
    matrix is known.  ``-inf`` when the matrix has an infinite entry among the
    terminals' cheapest links (an infeasible or directed instance it cannot bound).
    """
    k = costs.shape[0] - 2
    if k < 0:
        return -np.inf
    everything = np.arange(1, k + 1)
    bound = max(zeta_remaining(costs, 0, everything), mst_remaining(costs, 0, everything))
    return float(bound) if np.isfinite(bound) else -np.inf
