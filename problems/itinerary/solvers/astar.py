"""Forward A* over the planning domain of thesis §3.3.3 (Table 3.4), the §3.3.5 baseline.

A planning state is ``(u, R)``: the vehicle stands on graph node ``u`` and the
mandatory nodes ``R`` are still to visit.  Successors follow the graph's arcs;
entering a node of ``R`` removes it; the goal is ``(dest, ∅)``.  Unlike the
mandatory search tree, this works on the original graph, so A* benefits from
its structure (thesis §3.3.5, Table 3.5: few hundred states at ``k = 12``).

The heuristic is the thesis' MST bound on the shortest-path closure: ``MST(R)`` on
``min(dist, dist.T)`` + cheapest ``dist[u, R]`` + cheapest ``dist[R, dest]``; it is
admissible (see :func:`~maneuver.problems.itinerary.solvers.bounds.mst_remaining`).
It reads only the distances from every node to the mandatory nodes and the
destination (``n x (k + 1)``), never an ``n x n`` matrix, so it runs on road-map
graphs too.  The MST and the ``R -> dest`` part are memoized per ``R``, together
with the ``u -> R`` part for every ``u`` at once, so pricing a state is two list
look-ups; once those vectors would hold more than :data:`VECTOR_CACHE_ENTRIES`
values (large graphs), the ``u -> R`` part of a new ``R`` is computed per state.
States are integers ``R * n + u`` in a ``heapq``; a state whose ``g`` improves is
pushed again even if already expanded (re-opening), so the result stays optimal
should the heuristic be inconsistent (floating rounding is enough for that).

A :class:`ValueEstimator` (the §4.2 learned value, ``gcn_value``) may replace the MST
heuristic: the successors of an expanded state are priced in ONE call (one batched
forward pass), each state once.  A learned ``h`` is not admissible, so the walk
found is then never claimed optimal and no bound is given.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from maneuver.budget import Deadline
from maneuver.problems.itinerary.solvers.bounds import (
    FAST_MASK_BITS,
    mask_indices,
    minimum_spanning_tree_weight,
)
from maneuver.problems.itinerary.solvers.heuristics import nearest_neighbour_two_opt

__all__ = ["HEURISTICS", "AStarOutcome", "ValueEstimator", "astar_planning_domain"]

#: Heuristic names accepted by :func:`astar_planning_domain`.
HEURISTICS = ("mst", "zero")

_CHECK_EVERY = 256

#: Heuristic values kept as per-``R`` vectors over all nodes (about 32 bytes each).
VECTOR_CACHE_ENTRIES = 1 << 22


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


class ValueEstimator(Protocol):
    """Estimates of the remaining cost of planning states, many at once."""

    def estimate(self, nodes: np.ndarray, remaining: np.ndarray) -> np.ndarray:
        """``h`` of the states ``(nodes[i], remaining[i])``: ``nodes`` int ``(N,)`` graph
        nodes, ``remaining`` bool ``(N, k)`` over the ``mandatory`` array given to
        :func:`astar_planning_domain` (True: still to visit); float ``(N,)``."""
        ...


class _LearnedHeuristic:
    """``h`` from a :class:`ValueEstimator`, memoized per state; the goal costs 0."""

    def __init__(self, estimator: ValueEstimator, n: int, k: int, goal: int) -> None:
        self.estimator = estimator
        self.n = n
        self.bits = [1 << index for index in range(k)]
        self.goal = goal
        self.known: dict[int, float] = {goal: 0.0}
        self.calls = 0

    def values(self, states: list[int]) -> list[float]:
        """``h`` of ``states`` (integers ``R * n + u``): one estimator call for the new ones."""
        fresh = [state for state in states if state not in self.known]
        if fresh:
            nodes = np.fromiter((state % self.n for state in fresh), dtype=np.int64,
                                count=len(fresh))
            remaining = np.array([[bool((state // self.n) & bit) for bit in self.bits]
                                  for state in fresh], dtype=bool).reshape(len(fresh),
                                                                           len(self.bits))
            estimates = np.asarray(self.estimator.estimate(nodes, remaining), np.float64)
            self.calls += 1
            for state, value in zip(fresh, estimates.tolist(), strict=True):
                self.known[state] = max(0.0, value) if math.isfinite(value) else math.inf
        return [self.known[state] for state in states]


class _MinimumSpanningTreeHeuristic:
    """Per remaining set ``R``: the vector ``h(u, R)`` over all graph nodes ``u``.

    ``costs`` is ``to_targets`` (``dest=None``): ``costs[u, c]`` is the cost from
    ``u`` to ``mandatory[c]`` for ``c < k`` and to the destination for ``c = k``; or
    the all-pairs matrix, with the destination's node index ``dest``.
    """

    def __init__(self, costs: np.ndarray, mandatory: np.ndarray,
                 dest: int | None = None) -> None:
        k = mandatory.size
        to_targets = costs if dest is None else costs[:, [*mandatory.tolist(), dest]]
        self.to_targets = to_targets
        self.to_dest = to_targets[:, k]
        between = to_targets[mandatory, :k]  # between[i, j] = dist[m_i, m_j]
        self.symmetric = np.minimum(between, between.T)
        self.mandatory_to_dest = to_targets[mandatory, k]
        self.size = k
        # int64 bit masks while they fit (the fast path); Python ints above.
        self.bits = (np.int64(1) << np.arange(k, dtype=np.int64)
                     if k <= FAST_MASK_BITS else None)
        self.cache: dict[int, list[float] | _LazyVector] = {}
        self.room = VECTOR_CACHE_ENTRIES

    def vector(self, remaining: int) -> list[float] | _LazyVector:
        cached = self.cache.get(remaining)
        if cached is not None:
            return cached
        if remaining == 0:
            values = self.to_dest
            self.cache[remaining] = cached = values.tolist()
            return cached
        selected = (mask_indices(remaining, self.size) if self.bits is None
                    else np.flatnonzero((remaining & self.bits) != 0))
        tree = minimum_spanning_tree_weight(self.symmetric[np.ix_(selected, selected)])
        constant = tree + self.mandatory_to_dest[selected].min()
        if self.room >= self.to_dest.size:
            self.room -= self.to_dest.size
            values = self.to_targets[:, selected].min(axis=1) + constant
            cached = values.tolist()
        else:
            cached = _LazyVector(self.to_targets, np.asarray(selected), constant)
        self.cache[remaining] = cached
        return cached


class _LazyVector:
    """``h(u, R)`` for one ``R``, computed for the nodes actually priced (large graphs)."""

    __slots__ = ("columns", "constant", "to_targets")

    def __init__(self, to_targets: np.ndarray, columns: np.ndarray, constant: float) -> None:
        self.to_targets = to_targets
        self.columns = columns
        self.constant = constant

    def __getitem__(self, u: int) -> float:
        return float(self.to_targets[u, self.columns].min() + self.constant)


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


def _fallback_walk(adjacency: list[list[tuple[int, float]]], closure: np.ndarray, start: int,
                   dest: int, mandatory: np.ndarray) -> list[int]:
    """Nearest neighbour + 2-opt order on the closure, expanded into graph walks."""
    terminals = np.concatenate(([start], mandatory, [dest])).astype(np.intp)
    order = nearest_neighbour_two_opt(closure).order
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


def _cost_inputs(dist: np.ndarray | None, start: int, dest: int, mandatory: np.ndarray,
                 heuristic: str, to_targets: np.ndarray | None, closure: np.ndarray | None,
                 estimator: ValueEstimator | None
                 ) -> tuple[np.ndarray | None, np.ndarray | None]:
    """``(to_targets, closure)``: cut from ``dist`` when given, else as passed, checked
    to hold what the heuristic and the budget fallback read (thesis §3.3.5)."""
    if dist is not None:
        dist = np.asarray(dist, np.float64)
        terminals = np.concatenate(([start], mandatory, [dest])).astype(np.intp)
        return dist[:, terminals[1:]], dist[np.ix_(terminals, terminals)]
    if closure is None or (heuristic == "mst" and to_targets is None and estimator is None):
        raise ValueError("give dist, or closure (and to_targets for the mst heuristic)")
    return to_targets, closure


def _adjacency_lists(out_indptr: np.ndarray, out_indices: np.ndarray,
                     out_weights: np.ndarray, n: int) -> list[list[tuple[int, float]]]:
    """``adjacency[u]``: ``u``'s out-arcs as ``(head, weight)`` Python pairs, so the
    search loop reads lists, never numpy scalars (thesis §3.3.3, Table 3.4 successors)."""
    indptr = np.asarray(out_indptr).tolist()
    heads = np.asarray(out_indices).tolist()
    weights = np.asarray(out_weights, dtype=np.float64).tolist()
    return [list(zip(heads[indptr[u]:indptr[u + 1]], weights[indptr[u]:indptr[u + 1]],
                     strict=True)) for u in range(n)]


def _mandatory_bits(mandatory: np.ndarray, n: int) -> list[int]:
    """``bit_of[v]``: the bit of ``R`` that entering ``v`` clears (0 off ``mandatory``)."""
    bit_of = [0] * n
    for index, node in enumerate(mandatory.tolist()):
        bit_of[node] = 1 << index
    return bit_of


def _trace_walk(parent: dict[int, int], first: int, goal: int, n: int) -> list[int]:
    """The graph nodes of the state path ``first .. goal`` read back through ``parent``."""
    walk = [goal]
    while walk[-1] != first:
        walk.append(parent[walk[-1]])
    return [state % n for state in reversed(walk)]


def astar_planning_domain(out_indptr: np.ndarray, out_indices: np.ndarray,
                          out_weights: np.ndarray, dist: np.ndarray | None, start: int,
                          dest: int, mandatory: np.ndarray, deadline: Deadline,
                          heuristic: str = "mst", *, to_targets: np.ndarray | None = None,
                          closure: np.ndarray | None = None,
                          estimator: ValueEstimator | None = None) -> AStarOutcome:
    """Optimal walk ``start -> dest`` through all ``mandatory`` nodes by forward A*.

    The graph is given by its out-arcs in CSR form (``out_indices[out_indptr[u]:
    out_indptr[u + 1]]`` are ``u``'s successors, ``out_weights`` their costs).
    Shortest-path costs come either as ``dist``, the all-pairs ``n x n`` matrix, or,
    with ``dist=None``, as ``to_targets`` (``n x (k + 1)``: column ``c`` the cost
    from every node to ``mandatory[c]``, the last column to ``dest``; needed by
    ``heuristic="mst"`` only) and ``closure`` (the ``(k + 2) x (k + 2)`` terminal
    matrix on ``[start, *mandatory, dest]``, for the budget fallback); they serve
    the heuristic and the fallback only.  ``mandatory`` excludes ``start`` and
    ``dest``.  ``heuristic="zero"`` is plain uniform-cost search.  On budget
    exhaustion the nearest-neighbour + 2-opt walk is returned unproven, with the
    least ``f`` still open as ``bound``.  ``estimator`` replaces ``heuristic`` by a
    learned value (see the module docstring): nothing is then proven and ``bound`` is
    ``-inf``.
    """
    if heuristic not in HEURISTICS:
        raise ValueError(f"unknown heuristic {heuristic!r}; known: {list(HEURISTICS)}")
    n = int(np.asarray(out_indptr).size - 1)
    mandatory = np.asarray(mandatory, dtype=np.intp)
    to_targets, closure = _cost_inputs(dist, start, dest, mandatory, heuristic, to_targets,
                                       closure, estimator)
    adjacency = _adjacency_lists(out_indptr, out_indices, out_weights, n)
    bit_of = _mandatory_bits(mandatory, n)
    first = ((1 << mandatory.size) - 1) * n + start
    goal = dest  # remaining set 0, standing on dest
    if estimator is not None:
        return _learned_astar(adjacency, bit_of, n, first, goal, mandatory, closure,
                              deadline, _LearnedHeuristic(estimator, n, mandatory.size, goal))
    estimate = (_MinimumSpanningTreeHeuristic(np.asarray(to_targets, np.float64), mandatory)
                if heuristic == "mst" else _ZeroHeuristic(n))
    root_h = estimate.vector((1 << mandatory.size) - 1)[start]
    # above the fast path one heuristic vector (an MST over |R|) costs milliseconds:
    # poll the deadline at every expansion there
    check_every = _CHECK_EVERY if mandatory.size <= FAST_MASK_BITS else 1
    # there the search rarely finishes and the fallback walk takes a tenth of a
    # second or more: made first, so that it never runs past the deadline
    ready = (_fallback_walk(adjacency, np.asarray(closure, np.float64), start, dest,
                            mandatory) if mandatory.size > FAST_MASK_BITS else None)
    search = _best_first(adjacency, bit_of, n, first, goal, estimate, root_h, check_every,
                         deadline)
    stats = {"states_expanded": search.expanded, "states_generated": search.generated,
             "heuristic": heuristic}
    if search.reached:
        cost = search.best_g[goal]
        return AStarOutcome(_trace_walk(search.parent, first, goal, n), cost, True, cost,
                            stats)
    if search.complete:  # OPEN ran dry: dest cannot be reached through every mandatory node
        return AStarOutcome([], math.inf, True, math.inf, stats)
    path = ready if ready is not None else _fallback_walk(
        adjacency, np.asarray(closure, np.float64), start, dest, mandatory)
    cost = _walk_cost(adjacency, path)
    return AStarOutcome(path, cost, False, min(max(search.open_bound(root_h), root_h), cost),
                        stats)


@dataclass
class _Search:
    """What one best-first run left: ``g`` and parent per state, OPEN, counters, and
    whether it reached the goal or emptied OPEN (neither: the budget stopped it)."""

    best_g: dict[int, float]
    parent: dict[int, int]
    heap: list[tuple[float, float, int]]
    expanded: int
    generated: int
    reached: bool
    complete: bool

    def open_bound(self, root_h: float) -> float:
        """The least ``f`` still open after a stop (``root_h`` when OPEN is empty): a
        lower bound on every walk not yet found, as the heuristic is admissible."""
        heap, best_g = self.heap, self.best_g
        while heap and -heap[0][1] > best_g[heap[0][2]]:
            heapq.heappop(heap)
        return heap[0][0] if heap else root_h


def _best_first(adjacency: list[list[tuple[int, float]]], bit_of: list[int], n: int,
                first: int, goal: int,
                estimate: _MinimumSpanningTreeHeuristic | _ZeroHeuristic, root_h: float,
                check_every: int, deadline: Deadline) -> _Search:
    """A* with re-opening from ``first`` until ``goal`` is popped, OPEN is empty or the
    deadline (polled every ``check_every`` expansions) stops it (thesis §3.3.5)."""
    best_g = {first: 0.0}
    parent: dict[int, int] = {}
    heap: list[tuple[float, float, int]] = [(root_h, -0.0, first)]
    expanded = generated = 0
    complete = reached = False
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
    return _Search(best_g, parent, heap, expanded, generated, reached, complete)


def _learned_astar(adjacency: list[list[tuple[int, float]]], bit_of: list[int], n: int,
                   first: int, goal: int, mandatory: np.ndarray, closure: np.ndarray | None,
                   deadline: Deadline, learned: _LearnedHeuristic) -> AStarOutcome:
    """A* (with re-opening) under a learned ``h``: successors priced in one batch."""
    best_g = {first: 0.0}
    parent: dict[int, int] = {}
    heap: list[tuple[float, float, int]] = [(learned.values([first])[0], -0.0, first)]
    expanded = generated = 0
    complete = reached = False
    # made first on large missions, as in the plain search: never past the deadline
    ready = (_fallback_walk(adjacency, np.asarray(closure, np.float64), first % n, goal,
                            mandatory) if mandatory.size > FAST_MASK_BITS else None)
    while True:
        if not heap:
            complete = True
            break
        f, negative_g, state = heapq.heappop(heap)
        g = -negative_g
        if g > best_g[state]:
            continue
        if state == goal:
            reached = True
            break
        expanded += 1
        if deadline.expired() or deadline.nodes_exhausted(expanded):  # a forward pass each
            heapq.heappush(heap, (f, negative_g, state))
            break
        remaining, u = divmod(state, n)
        improved: list[tuple[int, float]] = []
        for v, w in adjacency[u]:
            successor = (remaining & ~bit_of[v]) * n + v
            next_g = g + w
            if next_g < best_g.get(successor, math.inf):
                best_g[successor] = next_g
                parent[successor] = state
                improved.append((successor, next_g))
        if improved:
            generated += len(improved)
            for (successor, next_g), h in zip(
                    improved, learned.values([s for s, _ in improved]), strict=True):
                heapq.heappush(heap, (next_g + h, -next_g, successor))
    stats = {"states_expanded": expanded, "states_generated": generated,
             "heuristic": "learned", "estimator_calls": learned.calls}
    if reached:
        return AStarOutcome(_trace_walk(parent, first, goal, n), best_g[goal], False,
                            -math.inf, stats)
    if complete:  # OPEN ran dry: no walk exists (h never hides a reachable state)
        return AStarOutcome([], math.inf, True, math.inf, stats)
    path = ready if ready is not None else _fallback_walk(
        adjacency, np.asarray(closure, np.float64), first % n, goal, mandatory)
    return AStarOutcome(path, _walk_cost(adjacency, path), False, -math.inf, stats)
