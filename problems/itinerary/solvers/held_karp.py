"""Held-Karp dynamic programming over subsets of mandatory terminals.

The thesis' DP baseline (thesis §3.3.5, Table 3.5) searches the mandatory search
tree; this is the proper subset DP instead, ``O(2^k k^2)`` time and ``O(2^k k)``
memory, with ``dp[S, j]`` the cheapest way to leave the start, visit exactly the
set ``S`` and stand on ``j ∈ S``::

    dp[S, j] = min_{i ∈ S \\ {j}} dp[S \\ {j}, i] + C[i, j]

Subsets are processed by popcount layers, each layer in one numpy pass per ``j``; up
to :data:`ONE_PASS_LAYERS_UP_TO` mandatory nodes in one pass per layer instead, over
every ``(S, j)`` pair of the layer at once, from index plans computed once per ``k``
(the online phase solves many small missions: at ``k = 12`` the per-``j`` passes cost
more in numpy calls than in arithmetic).  Both do the same float operations.
Columns of ``dp`` are stored in layer order, so a layer reads only the previous
layer's block (a much smaller working set than the whole table).  The order is
rebuilt by recomputing the argmin along the optimal path only (``k`` steps of
``O(k)``): the same float operations as the forward pass, hence the same parent a
parent table would hold, without its memory.
"""

from __future__ import annotations

import functools
import os

import numpy as np

from maneuver.budget import Deadline
from maneuver.problems.itinerary.paths.terminals import OrderSolution, order_cost
from maneuver.problems.itinerary.solvers.bounds import zeta_remaining
from maneuver.problems.itinerary.solvers.heuristics import nearest_neighbour_two_opt

__all__ = ["DEFAULT_MAX_STATES", "held_karp"]

#: About 2 GiB: 8 bytes per ``(S, j)`` entry plus 16 bytes of index per subset.
DEFAULT_MAX_STATES = (2 << 30) // 10

#: Up to this many mandatory nodes a layer is one numpy pass (its ``k x pairs`` scratch
#: stays under 16 MB at 16); above, one pass per ``j`` keeps the scratch small.
ONE_PASS_LAYERS_UP_TO = 16


def _subsets_by_popcount(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Subsets sorted by size, each size's block boundaries, and each subset's position
    (kept for the small ``k`` of the one-pass layers, computed afresh above)."""
    if k <= ONE_PASS_LAYERS_UP_TO:
        return _cached_subsets(k)
    return _compute_subsets(k)


@functools.lru_cache(maxsize=ONE_PASS_LAYERS_UP_TO)
def _cached_subsets(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    arrays = _compute_subsets(k)
    for array in arrays:
        array.setflags(write=False)
    return arrays


def _compute_subsets(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    masks = np.arange(1 << k, dtype=np.int64)
    sizes = np.zeros(1 << k, dtype=np.int8)
    for bit in range(k):
        sizes += ((masks >> bit) & 1).astype(np.int8)
    layered = np.argsort(sizes, kind="stable")
    boundaries = np.concatenate(([0], np.cumsum(np.bincount(sizes, minlength=k + 1))))
    position = np.empty_like(layered)
    position[layered] = np.arange(layered.size)
    return layered, boundaries, position


@functools.lru_cache(maxsize=ONE_PASS_LAYERS_UP_TO)
def _layer_plans(k: int) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...]:
    """Per layer size ``2..k``: for every pair (subset ``S`` of the size, ``j`` in ``S``)
    the column of ``S \\ {j}``, ``j``, and the column of ``S`` (read-only arrays)."""
    layered, boundaries, position = _subsets_by_popcount(k)
    plans = []
    for size in range(2, k + 1):
        start = boundaries[size]
        layer = layered[start:boundaries[size + 1]]
        previous, owners, targets = [], [], []
        for j in range(k):
            holds_j = ((layer >> j) & 1).astype(bool)
            previous.append(position[layer[holds_j] ^ (1 << j)])
            owners.append(np.full(int(holds_j.sum()), j, dtype=np.int64))
            targets.append(start + np.flatnonzero(holds_j))
        plan = tuple(np.concatenate(part) for part in (previous, owners, targets))
        for array in plan:
            array.setflags(write=False)
        plans.append(plan)
    return tuple(plans)


def _fallback(costs: np.ndarray, deadline: Deadline, reason: str,
              states: int, detail: str) -> OrderSolution:
    """Best cheap order when the DP cannot finish; the root ``zeta`` as bound."""
    k = costs.shape[0] - 2
    heuristic = nearest_neighbour_two_opt(costs, deadline)
    bound = min(zeta_remaining(costs, 0, np.arange(1, k + 1)), heuristic.cost)
    return OrderSolution(heuristic.order, heuristic.cost, False, bound,
                         {"states": states, "skipped": reason, "skipped_detail": detail})


#: Below this many bytes the DP does not ask the system how much memory is free.
_CHECK_MEMORY_ABOVE = 1 << 28


def _bytes_needed(k: int) -> int:
    """What the DP allocates at its peak: the ``k x 2^k`` float table, and per subset
    its mask, size, layered index, position and the argsort's scratch."""
    return (1 << k) * (8 * k + 8 + 1 + 8 + 8 + 8)


def available_memory() -> int | None:
    """Bytes of memory available now (``MemAvailable`` on Linux), ``None`` if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):
        return None


def held_karp(costs: np.ndarray, deadline: Deadline,
              max_states: int | None = None) -> OrderSolution:
    """Optimal order by Held-Karp DP, or the 2-opt order if memory or time runs out.

    ``max_states`` caps ``2^k * k``; beyond it the DP is not started and the
    nearest-neighbour + 2-opt order is returned unproven (``stats["skipped"] =
    "memory"``, ``stats["skipped_detail"]`` says why); so it is when the table would
    not fit the memory available now.  The deadline is polled per ``(layer, j)``
    pass; on expiry the same fallback is returned with ``stats["skipped"] = "time"``.
    ``stats["states"]`` counts the ``(S, j)`` entries computed.
    """
    k = costs.shape[0] - 2
    if k <= 1:
        order = tuple(range(1, k + 1))
        cost = order_cost(costs, order)
        return OrderSolution(order, cost, True, cost, {"states": k})
    limit = DEFAULT_MAX_STATES if max_states is None else max_states
    states_needed = (1 << k) * k
    if states_needed > limit:
        return _fallback(costs, deadline, "memory", 0,
                         f"the DP over {k} mandatory nodes needs {states_needed:,} states, "
                         f"above max_states = {limit:,}")
    needed = _bytes_needed(k)
    available = available_memory() if needed > _CHECK_MEMORY_ABOVE else None
    if available is not None and needed > available:
        return _fallback(costs, deadline, "memory", 0,
                         f"the DP over {k} mandatory nodes needs {needed / 2**30:.1f} GiB, "
                         f"{available / 2**30:.1f} GiB are available")
    try:
        return _held_karp(costs, deadline, k)
    except MemoryError:
        return _fallback(costs, deadline, "memory", 0,
                         f"the DP over {k} mandatory nodes ran out of memory "
                         f"({needed / 2**30:.1f} GiB)")


def _held_karp(costs: np.ndarray, deadline: Deadline, k: int) -> OrderSolution:
    dest = k + 1

    arcs = np.array(costs[1:dest, 1:dest], dtype=np.float64)
    np.fill_diagonal(arcs, np.inf)
    layered, boundaries, position = _subsets_by_popcount(k)
    dp = np.full((k, 1 << k), np.inf)
    for j in range(k):
        dp[j, position[1 << j]] = costs[0, j + 1]
    states = k
    if k <= ONE_PASS_LAYERS_UP_TO:
        for previous, owners, targets in _layer_plans(k):
            if deadline.expired():
                return _fallback(costs, deadline, "time", states,
                                 "the time limit ran out during the DP")
            candidates = dp[:, previous]
            candidates += arcs[:, owners]
            dp[owners, targets] = candidates.min(axis=0)
            states += previous.size
        return _optimal_order(costs, dp, arcs, position, k, states)
    for size in range(2, k + 1):
        start = boundaries[size]
        layer = layered[start:boundaries[size + 1]]
        for j in range(k):
            if deadline.expired():
                return _fallback(costs, deadline, "time", states,
                                 "the time limit ran out during the DP")
            holds_j = ((layer >> j) & 1).astype(bool)
            previous = position[layer[holds_j] ^ (1 << j)]
            candidates = dp[:, previous]
            candidates += arcs[:, j, None]
            dp[j, start + np.flatnonzero(holds_j)] = candidates.min(axis=0)
            states += previous.size
    return _optimal_order(costs, dp, arcs, position, k, states)


def _optimal_order(costs: np.ndarray, dp: np.ndarray, arcs: np.ndarray,
                   position: np.ndarray, k: int, states: int) -> OrderSolution:
    """The order of the full table's optimum, rebuilt backwards along its argmins."""
    dest = k + 1
    full = (1 << k) - 1
    closing = dp[:, position[full]] + costs[1:dest, dest]
    last = int(np.argmin(closing))
    cost = float(closing[last])
    reversed_order = [last]
    mask = full
    while mask != 1 << last:
        previous = mask ^ (1 << last)
        last = int(np.argmin(dp[:, position[previous]] + arcs[:, last]))
        reversed_order.append(last)
        mask = previous
    order = tuple(j + 1 for j in reversed(reversed_order))
    return OrderSolution(order, cost, True, cost, {"states": states})
