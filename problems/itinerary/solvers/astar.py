"""Forward A* over the planning domain of thesis §3.3.3 (Table 3.4), the §3.3.5 baseline.

A planning state is ``(u, R)``: the vehicle stands on graph node ``u`` and the
mandatory nodes ``R`` are still to visit.  Successors follow the graph's arcs;
entering a node of ``R`` removes it; the goal is ``(dest, ∅)``.  Unlike the
mandatory search tree, this works on the original graph, so A* benefits from
its structure (thesis §3.3.5, Table 3.5: few hundred states at ``k = 12``).

The heuristic is the thesis' MST bound on the shortest-path closure: ``MST(R)`` on
``min(dist, dist.T)`` + cheapest ``dist[u, R]`` + cheapest ``dist[R, dest]``; it is
admissible (see :func:`~maneuver.problems.itinerary.solvers.bounds.mst_remaining`).
The MST and the ``R -> dest`` part are memoized per ``R``, together with the
``u -> R`` part for every ``u`` at once, so pricing a state is two list look-ups.
States are integers ``R * n + u`` in a ``heapq``; a state whose ``g`` improves is
pushed again even if already expanded (re-opening), so the result stays optimal
should the heuristic be inconsistent (floating rounding is enough for that).
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from maneuver.budget import Deadline
from maneuver.problems.itinerary.solvers.bounds import (
    FAST_MASK_BITS,
    mask_indices,
    minimum_spanning_tree_weight,
)
from maneuver.problems.itinerary.solvers.heuristics import nearest_neighbour_two_opt

__all__ = ["HEURISTICS", "AStarOutcome", "astar_planning_domain"]

#: Heuristic names accepted by :func:`astar_planning_domain`.
HEURISTICS = ("mst", "zero")

_CHECK_EVERY = 256


@dataclass
class AStarOutcome:
    """A walk in the graph and what A* proved about it.

    ``path`` lists graph nodes from start to dest (empty when dest cannot be
    reached, then ``cost`` is ``inf``); ``bound`` is a proven lower bound.
    """

    path: list[int]
    cost: float
    proven_optimal: bool
    bound: float
    stats: dict[str, Any] = field(default_factory=dict)


class _MinimumSpanningTreeHeuristic:
    """Per remaining set ``R``: the vector ``h(u, R)`` over all graph nodes ``u``."""

    def __init__(self, dist: np.ndarray, mandatory: np.ndarray, dest: int) -> None:
        self.dist = dist
        self.mandatory = mandatory
        self.dest = dest
        self.symmetric = np.minimum(dist, dist.T)
        # int64 bit masks while they fit (the fast path); Python ints above.
        self.bits = (np.int64(1) << np.arange(mandatory.size, dtype=np.int64)
                     if mandatory.size <= FAST_MASK_BITS else None)
        self.cache: dict[int, list[float]] = {}

    def vector(self, remaining: int) -> list[float]:
        cached = self.cache.get(remaining)
        if cached is not None:
            return cached
        if remaining == 0:
            values = self.dist[:, self.dest]
        else:
            selected = (mask_indices(remaining, self.mandatory.size) if self.bits is None
                        else (remaining & self.bits) != 0)
            nodes = self.mandatory[selected]
            tree = minimum_spanning_tree_weight(self.symmetric[np.ix_(nodes, nodes)])
            values = self.dist[:, nodes].min(axis=1) + (tree + self.dist[nodes, self.dest].min())
        cached = self.cache[remaining] = values.tolist()
        return cached


class _ZeroHeuristic:
    def __init__(self, size: int) -> None:
        self.zeros = [0.0] * size

    def vector(self, remaining: int) -> list[float]:
        return self.zeros


def _shortest_walk(adjacency: list[list[tuple[int, float]]], source: int,
                   target: int) -> list[int]:
    """Dijkstra from ``source`` to ``target`` (only used by the budget fallback)."""
    best = {source: 0.0}
    parent: dict[int, int] = {}
    heap = [(0.0, source)]
    while heap:
        g, u = heapq.heappop(heap)
        if u == target:
            break
        if g > best[u]:
            continue
        for v, w in adjacency[u]:
            if g + w < best.get(v, math.inf):
                best[v] = g + w
                parent[v] = u
                heapq.heappush(heap, (g + w, v))
    walk = [target]
    while walk[-1] != source:
        walk.append(parent[walk[-1]])
    return walk[::-1]


def _fallback_walk(adjacency: list[list[tuple[int, float]]], dist: np.ndarray, start: int,
                   dest: int, mandatory: np.ndarray) -> list[int]:
    """Nearest neighbour + 2-opt order on the closure, expanded into graph walks."""
    terminals = np.concatenate(([start], mandatory, [dest])).astype(np.intp)
    order = nearest_neighbour_two_opt(dist[np.ix_(terminals, terminals)]).order
    stops = [start, *(int(terminals[t]) for t in order), dest]
    walk = [start]
    for source, target in itertools.pairwise(stops):
        walk.extend(_shortest_walk(adjacency, source, target)[1:])
    return walk


def _walk_cost(adjacency: list[list[tuple[int, float]]], walk: Sequence[int]) -> float:
    total = 0.0
    for u, v in itertools.pairwise(walk):
        total += min(w for x, w in adjacency[u] if x == v)
    return total


def astar_planning_domain(out_indptr: np.ndarray, out_indices: np.ndarray,
                          out_weights: np.ndarray, dist: np.ndarray, start: int, dest: int,
                          mandatory: np.ndarray, deadline: Deadline,
                          heuristic: str = "mst") -> AStarOutcome:
    """Optimal walk ``start -> dest`` through all ``mandatory`` nodes by forward A*.

    The graph is given by its out-arcs in CSR form (``out_indices[out_indptr[u]:
    out_indptr[u + 1]]`` are ``u``'s successors, ``out_weights`` their costs);
    ``dist`` is the all-pairs shortest-path matrix, used by the heuristic only.
    ``mandatory`` excludes ``start`` and ``dest``.  ``heuristic="zero"`` is plain
    uniform-cost search.  On budget exhaustion the nearest-neighbour + 2-opt walk
    is returned unproven, with the least ``f`` still open as ``bound``.
    """
    if heuristic not in HEURISTICS:
        raise ValueError(f"unknown heuristic {heuristic!r}; known: {list(HEURISTICS)}")
    n = int(dist.shape[0])
    mandatory = np.asarray(mandatory, dtype=np.intp)
    indptr = np.asarray(out_indptr).tolist()
    heads = np.asarray(out_indices).tolist()
    weights = np.asarray(out_weights, dtype=np.float64).tolist()
    adjacency = [list(zip(heads[indptr[u]:indptr[u + 1]], weights[indptr[u]:indptr[u + 1]],
                          strict=True)) for u in range(n)]
    bit_of = [0] * n
    for index, node in enumerate(mandatory.tolist()):
        bit_of[node] = 1 << index
    estimate = (_MinimumSpanningTreeHeuristic(np.asarray(dist, np.float64), mandatory, dest)
                if heuristic == "mst" else _ZeroHeuristic(n))

    first = ((1 << mandatory.size) - 1) * n + start
    goal = dest  # remaining set 0, standing on dest
    best_g = {first: 0.0}
    parent: dict[int, int] = {}
    root_h = estimate.vector((1 << mandatory.size) - 1)[start]
    heap: list[tuple[float, float, int]] = [(root_h, -0.0, first)]
    expanded = generated = 0
    complete = reached = False
    # above the fast path one heuristic vector (an MST over |R|) costs milliseconds:
    # poll the deadline at every expansion there
    check_every = _CHECK_EVERY if mandatory.size <= FAST_MASK_BITS else 1
    while True:
        if not heap:
            complete = True
            break
        f, negative_g, state = heapq.heappop(heap)
        g = -negative_g
        if g > best_g[state]:
            continue  # stale entry: a cheaper path to this state was pushed later
        if state == goal:
            reached = True
            break
        expanded += 1
        if expanded % check_every == 0 and (
            deadline.expired() or deadline.nodes_exhausted(expanded)
        ):
            heapq.heappush(heap, (f, negative_g, state))
            break
        remaining, u = divmod(state, n)
        for v, w in adjacency[u]:
            next_remaining = remaining & ~bit_of[v]
            successor = next_remaining * n + v
            next_g = g + w
            if next_g < best_g.get(successor, math.inf):
                best_g[successor] = next_g
                parent[successor] = state
                generated += 1
                h = estimate.vector(next_remaining)[v]
                heapq.heappush(heap, (next_g + h, -next_g, successor))
    stats = {"states_expanded": expanded, "states_generated": generated, "heuristic": heuristic}

    if reached:
        walk = [goal]
        while walk[-1] != first:
            walk.append(parent[walk[-1]])
        path = [state % n for state in reversed(walk)]
        cost = best_g[goal]
        return AStarOutcome(path, cost, True, cost, stats)
    if complete:  # OPEN ran dry: dest cannot be reached through every mandatory node
        return AStarOutcome([], math.inf, True, math.inf, stats)
    while heap and -heap[0][1] > best_g[heap[0][2]]:
        heapq.heappop(heap)
    bound = heap[0][0] if heap else root_h
    path = _fallback_walk(adjacency, dist, start, dest, mandatory)
    cost = _walk_cost(adjacency, path)
    return AStarOutcome(path, cost, False, min(max(bound, root_h), cost), stats)

