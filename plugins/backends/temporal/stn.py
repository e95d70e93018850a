"""Simple Temporal Networks, exactly (thesis §2.6).

An STN ``x[j] - x[i] ∈ [l, u]`` is consistent iff its distance graph (an edge
``i -> j`` of weight ``u`` and an edge ``j -> i`` of weight ``-l`` per difference) has
no negative cycle (Dechter, Meiri and Pearl, 1991).  The R-TDC search solves one at
many leaves (thesis §6.2.2.1), so speed matters as much as exactness:

- every bound is multiplied by the least common multiple of the denominators, so
  the shortest-path arithmetic runs on Python integers (exact, and several times
  faster than :class:`~fractions.Fraction`);
- negative cycles are found by a queue-based Bellman-Ford (SPFA) from a virtual
  source, which may start from a previous feasible potential (warm start: the lazy
  SAT loop of :mod:`.sat` re-checks nearly the same network many times);
- the earliest schedule is then one Dijkstra on the reduced costs (Johnson).
"""

from __future__ import annotations

import heapq
import math
from collections import deque
from collections.abc import Sequence
from fractions import Fraction

from maneuver.plugins.backends.temporal.model import Difference
from maneuver.plugins.backends.temporal.time_values import Time


class DifferencePool:
    """Differences scaled once to integers, so that subsets of them can be checked fast.

    Difference ``k`` gives edge ``2k`` (``earlier -> later``, weight ``upper``) and
    edge ``2k + 1`` (``later -> earlier``, weight ``-lower``) when finite.
    """

    __slots__ = ("differences", "edges", "n", "scale", "void")

    def __init__(self, n: int, differences: Sequence[Difference]) -> None:
        self.n = n
        self.differences = tuple(differences)
        scale = 1
        for d in self.differences:
            if d.later >= n or d.earlier >= n:
                raise ValueError(f"{d} names a variable >= n={n}")
            lower, upper = d.lower, d.upper
            if type(lower) is Fraction and lower.denominator != 1:
                scale = math.lcm(scale, lower.denominator)
            if type(upper) is Fraction and upper.denominator != 1:
                scale = math.lcm(scale, upper.denominator)
        self.scale = scale
        edges: list[tuple[tuple[int, int, int], ...]] = []
        void: list[bool] = []
        for d in self.differences:
            lower, upper = d.lower, d.upper
            pair: list[tuple[int, int, int]] = []
            up = low = None
            if type(upper) is Fraction:
                up = upper.numerator * (scale // upper.denominator)
                pair.append((d.earlier, d.later, up))
            if type(lower) is Fraction:
                low = lower.numerator * (scale // lower.denominator)
                pair.append((d.later, d.earlier, -low))
            edges.append(tuple(pair))
            if d.later == d.earlier:
                void.append((low is not None and low > 0) or (up is not None and up < 0))
            else:
                void.append(low is not None and up is not None and low > up)
        self.edges = tuple(edges)
        self.void = tuple(void)

    def _adjacency(self, members: Sequence[int]) -> list[list[tuple[int, int, int]]]:
        out: list[list[tuple[int, int, int]]] = [[] for _ in range(self.n)]
        for k in members:
            for tail, head, weight in self.edges[k]:
                out[tail].append((head, weight, k))
        return out

    def check(
        self, members: Sequence[int], potential: list[int] | None = None
    ) -> tuple[list[int] | None, list[int] | None]:
        """Consistency of the STN of pool differences ``members``.

        Returns ``(potential, None)`` with a feasible integer potential (``p[j] - p[i]
        <= scaled upper`` ...) or ``(None, cycle)`` with the pool indices of the
        differences on a negative cycle.  ``potential`` warm-starts the search.
        """
        void = self.void
        for k in members:
            if void[k]:
                return None, [k]
        out = self._adjacency(members)
        n = self.n
        dist = list(potential) if potential is not None else [0] * n
        pred_node = [-1] * n
        pred_diff = [-1] * n
        queue = deque(range(n))
        queued = [True] * n
        countdown = n  # look for a cycle of the predecessor graph every n relaxations
        while queue:
            u = queue.popleft()
            queued[u] = False
            base = dist[u]
            for v, weight, k in out[u]:
                candidate = base + weight
                if candidate < dist[v]:
                    dist[v] = candidate
                    pred_node[v] = u
                    pred_diff[v] = k
                    countdown -= 1
                    if not countdown:
                        countdown = n
                        cycle = _predecessor_cycle(pred_node, pred_diff)
                        if cycle is not None:
                            return None, cycle
                    if not queued[v]:
                        queued[v] = True
                        queue.append(v)
        return dist, None

    def earliest(self, members: Sequence[int], potential: list[int]) -> tuple[Fraction, ...]:
        """The earliest schedule (``x[0] = 0``) of a consistent subset, exactly.

        ``x[i] = -dist(i, 0)`` where a path to the reference bounds ``i`` below;
        a timepoint not bounded below by the reference is placed at the latest time
        ``<= 0`` that the rest allows, so the schedule is always finite.
        """
        n = self.n
        incoming: list[list[tuple[int, int]]] = [[] for _ in range(n)]
        for k in members:
            for tail, head, weight in self.edges[k]:
                incoming[head].append((tail, weight))
        # Dijkstra from 0 on the reversed graph with reduced costs w + p[tail] - p[head].
        reduced = [-1] * n  # -1: not reached
        reduced[0] = 0
        heap = [(0, 0)]
        done = [False] * n
        while heap:
            key, v = heapq.heappop(heap)
            if done[v]:
                continue
            done[v] = True
            pv = potential[v]
            for u, weight in incoming[v]:
                candidate = key + weight + potential[u] - pv
                if not done[u] and (reduced[u] < 0 or candidate < reduced[u]):
                    reduced[u] = candidate
                    heapq.heappush(heap, (candidate, u))
        p0 = potential[0]
        scaled: list[int | None] = [
            potential[i] - p0 - reduced[i] if done[i] else None for i in range(n)]
        free = [i for i in range(n) if scaled[i] is None]
        if free:
            _place_unbounded(free, scaled, self._adjacency(members))
        scale = self.scale
        return tuple(Fraction(value, scale) for value in scaled)  # type: ignore[arg-type]


def _predecessor_cycle(pred_node: list[int], pred_diff: list[int]) -> list[int] | None:
    """The differences of a cycle of the predecessor graph, if it has one, in O(n).

    Every such cycle is negative (Bellman-Ford only lowers distances), and one
    appears after finitely many relaxations when a negative cycle exists.
    """
    n = len(pred_node)
    stamp = [0] * n
    for start in range(n):
        if stamp[start]:
            continue
        node = start
        while node >= 0 and not stamp[node]:
            stamp[node] = start + 1
            node = pred_node[node]
        if node >= 0 and stamp[node] == start + 1:
            anchor = node
            cycle = [pred_diff[node]]
            node = pred_node[node]
            while node != anchor:
                cycle.append(pred_diff[node])
                node = pred_node[node]
            cycle.reverse()
            return list(dict.fromkeys(cycle))
    return None


def _place_unbounded(
    free: list[int], scaled: list[int | None], out: list[list[tuple[int, int, int]]]
) -> None:
    """Latest times ``<= 0`` for the timepoints with no lower bound from the reference.

    No edge leads from such a timepoint to a bounded one (it would bound it), so only
    ceilings ``x[j] <= x[i] + w`` from placed timepoints and edges among the free ones
    remain: a shortest-path problem with no negative cycle.
    """
    is_free = [False] * len(scaled)
    for j in free:
        is_free[j] = True
        scaled[j] = 0
    for i, value in enumerate(scaled):
        if is_free[i]:
            continue
        for v, weight, _ in out[i]:
            if is_free[v] and value + weight < scaled[v]:  # type: ignore[operator]
                scaled[v] = value + weight  # type: ignore[operator]
    queue = deque(free)
    queued = [is_free[i] for i in range(len(scaled))]
    while queue:
        u = queue.popleft()
        queued[u] = False
        for v, weight, _ in out[u]:
            if is_free[v] and scaled[u] + weight < scaled[v]:  # type: ignore[operator]
                scaled[v] = scaled[u] + weight  # type: ignore[operator]
                if not queued[v]:
                    queued[v] = True
                    queue.append(v)


def solve_stn(
    n: int, differences: Sequence[Difference]
) -> tuple[tuple[Fraction, ...] | None, list[int] | None]:
    """Solve an STN on ``n`` variables exactly (thesis §2.6).

    Returns ``(schedule, None)`` with the earliest schedule (``schedule[0] == 0``),
    or ``(None, cycle)`` with the indices (into ``differences``) of the differences on
    a negative cycle: together they are infeasible, a valid learned clause.
    """
    pool = DifferencePool(n, differences)
    members = range(len(pool.differences))
    potential, cycle = pool.check(members)
    if potential is None:
        return None, cycle
    return pool.earliest(members, potential), None


def minimal_network(n: int, differences: Sequence[Difference]) -> list[list[Time]] | None:
    """All-pairs tightest bounds by Floyd-Warshall, exactly; ``None`` if inconsistent.

    ``result[i][j]`` is the least upper bound of ``x[j] - x[i]`` (``inf`` when
    unbounded); the tightest interval of ``x[j] - x[i]`` is thus
    ``[-result[j][i], result[i][j]]``.
    """
    pool = DifferencePool(n, differences)
    if any(d.void for d in pool.differences):
        return None
    total = sum(abs(w) for pair in pool.edges for _, _, w in pair)
    big = 2 * total + 1  # no path; any real distance lies in [-total, total]
    dist = [[big] * n for _ in range(n)]
    for i in range(n):
        dist[i][i] = 0
    for pair in pool.edges:
        for tail, head, weight in pair:
            if weight < dist[tail][head]:
                dist[tail][head] = weight
    if 2 * big < 2**62:
        import numpy as np

        matrix = np.array(dist, dtype=np.int64)
        for k in range(n):
            np.minimum(matrix, matrix[:, k, None] + matrix[None, k, :], out=matrix)
            matrix[matrix > total] = big
            if matrix[k, k] < 0 or (np.diagonal(matrix) < 0).any():
                return None
        dist = matrix.tolist()
    else:
        for k in range(n):
            row_k = dist[k]
            finite_k = [(j, w) for j, w in enumerate(row_k) if w < big]
            for i in range(n):
                via = dist[i][k]
                if via >= big:
                    continue
                row_i = dist[i]
                for j, w in finite_k:
                    if via + w < row_i[j]:
                        row_i[j] = via + w
            if any(dist[i][i] < 0 for i in range(n)):
                return None
    scale = pool.scale
    return [[math.inf if value >= big else Fraction(value, scale) for value in row]
            for row in dist]
