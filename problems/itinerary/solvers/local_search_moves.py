"""The moves of the local search on the terminal matrix, each priced in ``O(1)`` (thesis §4.3).

The thesis improves an order with 2-opt (Appendix B, Algorithm 8), which re-prices
the whole order after every candidate swap: ``O(k)`` per move and ``O(k^3)`` per
pass.  Here a move is priced in ``O(1)``:

- a **2-opt** move reverses ``tour[i..j]``; its two boundary arcs are replaced and,
  because ``C`` may be asymmetric, the arcs inside the segment change direction.
  With prefix sums ``F`` (forward arcs) and ``B`` (the same arcs reversed) the
  inner change is ``(B[j] - B[i]) - (F[j] - F[i])``: two subtractions (zero, and
  skipped, when ``C`` is symmetric);
- an **or-opt** move takes a segment of 1 to 3 terminals out and puts it back
  between two other neighbours, as is or reversed (reversed: the same prefix sums);
- **neighbour lists**: a move is only tried when it creates an arc from a terminal
  to one of its ``neighbours`` cheapest successors (or from one of its cheapest
  predecessors), and **don't-look bits** (a queue of terminals whose surroundings
  changed) keep a pass from scanning every pair;
- the **segment-local double bridge** of the kicks (swap two short adjacent
  segments: three arcs change, nothing is reversed, so it is valid on asymmetric
  costs).

The tour is the open path ``0 -> order -> k + 1`` with both ends fixed; every
routine works on plain Python lists (scalar access to a list is several times
faster than to a numpy array).  ``inf`` entries (a directed closure with pairs that
cannot reach each other) are replaced by a cost larger than any finite path, so an
order through one is always worse than any finite order.  The driver, iterated local
search, is :mod:`maneuver.problems.itinerary.solvers.local_search`.
"""

from __future__ import annotations

import itertools
import math
from collections import deque
from collections.abc import Sequence

import numpy as np

from maneuver.budget import Deadline

__all__ = ["OR_OPT_LENGTHS", "Descent", "PathState", "finite_costs", "neighbour_lists"]

#: Segment lengths that or-opt moves.
OR_OPT_LENGTHS = (1, 2, 3)


def finite_costs(costs: np.ndarray) -> np.ndarray:
    """``costs`` with ``inf`` replaced by a value above the cost of any finite path."""
    matrix = np.asarray(costs, dtype=np.float64)
    infinite = ~np.isfinite(matrix)
    if not infinite.any():
        return matrix
    finite = matrix[~infinite]
    largest = float(np.abs(finite).max()) if finite.size else 1.0
    return np.where(infinite, (largest + 1.0) * matrix.shape[0] * 4.0, matrix)


def neighbour_lists(costs: np.ndarray, count: int) -> tuple[list[list[int]], list[list[int]]]:
    """For each terminal, its ``count`` cheapest successors and predecessors.

    The start (0) is never a successor and the destination (``k + 1``) never a
    predecessor: neither can move.
    """
    size = costs.shape[0]
    count = max(1, min(count, size - 2))
    outgoing = costs.copy()
    np.fill_diagonal(outgoing, np.inf)
    outgoing[:, 0] = np.inf
    incoming = costs.T.copy()
    np.fill_diagonal(incoming, np.inf)
    incoming[:, size - 1] = np.inf
    successors = np.argpartition(outgoing, count - 1, axis=1)[:, :count]
    predecessors = np.argpartition(incoming, count - 1, axis=1)[:, :count]
    rows = np.arange(size)[:, None]
    successors = np.take_along_axis(
        successors, np.argsort(outgoing[rows, successors], axis=1, kind="stable"), axis=1)
    predecessors = np.take_along_axis(
        predecessors, np.argsort(incoming[rows, predecessors], axis=1, kind="stable"), axis=1)
    return successors.tolist(), predecessors.tolist()


class PathState:
    """A start-to-destination order being improved: the tour, positions, prefix sums.

    ``tour[0] = 0`` and ``tour[-1] = k + 1`` never move; ``position[t]`` is where
    terminal ``t`` is.  ``forward[p]`` is the cost of ``tour[0..p]`` and
    ``backward[p]`` the cost of the same arcs reversed (asymmetric matrices only).
    """

    def __init__(self, costs: np.ndarray, order: Sequence[int], symmetric: bool) -> None:
        self.matrix = costs
        self.rows: list[list[float]] = costs.tolist()
        self.symmetric = symmetric
        self.tour: list[int] = [0, *(int(t) for t in order), costs.shape[0] - 1]
        self.position = [0] * len(self.tour)
        for index, terminal in enumerate(self.tour):
            self.position[terminal] = index
        self.forward: list[float] = []
        self.backward: list[float] = []
        self.refresh_prefix()
        self.cost = self.total()

    def total(self) -> float:
        rows, tour = self.rows, self.tour
        return math.fsum(rows[a][b] for a, b in itertools.pairwise(tour))

    def refresh_prefix(self, start: int = 0) -> None:
        """Recompute the prefix sums (asymmetric costs only) from position ``start``."""
        if self.symmetric:
            return
        rows, tour = self.rows, self.tour
        if not self.forward:
            self.forward = [0.0] * len(tour)
            self.backward = [0.0] * len(tour)
            start = 0
        forward, backward = self.forward, self.backward
        start = max(0, start)
        f, b = forward[start], backward[start]
        for p in range(start, len(tour) - 1):
            a, c = tour[p], tour[p + 1]
            f += rows[a][c]
            b += rows[c][a]
            forward[p + 1] = f
            backward[p + 1] = b

    def snapshot(self) -> tuple[list[int], float]:
        return self.tour.copy(), self.cost

    def restore(self, tour: list[int], cost: float) -> None:
        self.tour = tour.copy()
        for index, terminal in enumerate(self.tour):
            self.position[terminal] = index
        self.cost = cost
        self.refresh_prefix()

    # -- 2-opt -------------------------------------------------------------------------

    def reversal_delta(self, i: int, j: int) -> float:
        """Cost change of reversing ``tour[i..j]`` (``1 <= i < j <= len - 2``)."""
        rows, tour = self.rows, self.tour
        before, first, last, after = tour[i - 1], tour[i], tour[j], tour[j + 1]
        delta = (rows[before][last] + rows[first][after]
                 - rows[before][first] - rows[last][after])
        return delta + self.reversal_inner(i, j)

    def reverse(self, i: int, j: int, delta: float) -> None:
        tour, position = self.tour, self.position
        tour[i:j + 1] = tour[i:j + 1][::-1]
        for p in range(i, j + 1):
            position[tour[p]] = p
        self.cost += delta
        self.refresh_prefix(i - 1)

    # -- or-opt ------------------------------------------------------------------------

    def reversal_inner(self, i: int, j: int) -> float:
        """Cost change of the arcs inside ``tour[i..j]`` when the segment is walked
        backwards (zero on a symmetric matrix)."""
        if self.symmetric:
            return 0.0
        return (self.backward[j] - self.backward[i]) - (self.forward[j] - self.forward[i])

    def move_delta(self, i: int, j: int, gap: int, reversed_: bool) -> float:
        """Cost change of moving ``tour[i..j]`` between ``tour[gap]`` and
        ``tour[gap + 1]`` (``gap`` outside ``i - 1..j``), reversed or not."""
        rows, tour = self.rows, self.tour
        before, first, last, after = tour[i - 1], tour[i], tour[j], tour[j + 1]
        left, right = tour[gap], tour[gap + 1]
        delta = rows[before][after] - rows[before][first] - rows[last][after] \
            - rows[left][right]
        if reversed_:
            delta += rows[left][last] + rows[first][right] + self.reversal_inner(i, j)
        else:
            delta += rows[left][first] + rows[last][right]
        return delta

    def move(self, i: int, j: int, gap: int, reversed_: bool, delta: float) -> None:
        tour = self.tour
        segment = tour[i:j + 1]
        if reversed_:
            segment.reverse()
        del tour[i:j + 1]
        insert_at = gap + 1 if gap < i else gap + 1 - len(segment)
        tour[insert_at:insert_at] = segment
        low, high = min(i, insert_at), max(j, insert_at + len(segment) - 1)
        position = self.position
        for p in range(low, high + 1):
            position[tour[p]] = p
        self.cost += delta
        self.refresh_prefix(low - 1)

    # -- kicks -------------------------------------------------------------------------

    def swap_segments(self, first: int, middle: int, end: int) -> list[int]:
        """Swap ``tour[first..middle-1]`` and ``tour[middle..end-1]`` (a double bridge
        on a path); returns the terminals whose arcs changed."""
        tour, rows = self.tour, self.rows
        a, b = tour[first - 1], tour[first]
        c, d = tour[middle - 1], tour[middle]
        e, f = tour[end - 1], tour[end]
        delta = (rows[a][d] + rows[e][b] + rows[c][f]
                 - rows[a][b] - rows[c][d] - rows[e][f])
        tour[first:end] = tour[middle:end] + tour[first:middle]
        position = self.position
        for p in range(first, end):
            position[tour[p]] = p
        self.cost += delta
        self.refresh_prefix(first - 1)
        return [a, b, c, d, e, f]


class Descent:
    """First-improvement descent driven by a queue of terminals to look at."""

    def __init__(self, state: PathState, successors: list[list[int]],
                 predecessors: list[list[int]], or_opt: bool, epsilon: float) -> None:
        self.state = state
        self.successors = successors
        self.predecessors = predecessors
        self.or_opt = or_opt
        self.epsilon = epsilon
        self.queued = [False] * len(state.tour)
        self.queue: deque[int] = deque()
        self.moves = 0

    def push(self, terminals: Sequence[int]) -> None:
        queued, queue = self.queued, self.queue
        for terminal in terminals:
            if not queued[terminal]:
                queued[terminal] = True
                queue.append(terminal)

    def run(self, deadline: Deadline | None) -> bool:
        """Improve until no queued terminal yields a move; False if the deadline hit."""
        queue, queued = self.queue, self.queued
        checks = 0
        while queue:
            checks += 1
            if deadline is not None and checks % 64 == 0 and deadline.expired():
                return False
            terminal = queue.popleft()
            queued[terminal] = False
            if self.improve_two_opt(terminal) or (self.or_opt and self.improve_or_opt(terminal)):
                self.moves += 1
        return True

    def _apply_reversal(self, i: int, j: int, delta: float) -> None:
        state = self.state
        tour = state.tour
        self.push((tour[i - 1], tour[i], tour[j], tour[j + 1]))
        state.reverse(i, j, delta)

    def improve_two_opt(self, a: int) -> bool:
        """Best 2-opt move creating an arc ``a -> c`` or ``c -> a`` with ``c`` a
        neighbour of ``a``; applied (and True) when it improves.

        The new arc must be cheaper than one of the two arcs it replaces at ``a``
        (the usual gain criterion): the sorted neighbour lists are scanned only up
        to there."""
        state = self.state
        tour, position, rows = state.tour, state.position, state.rows
        forward, backward = state.forward, state.backward
        last = len(tour) - 2
        p = position[a]
        symmetric = state.symmetric
        out_arc = rows[a][tour[p + 1]] if p <= last else -math.inf
        in_arc = rows[tour[p - 1]][a] if p >= 1 else -math.inf
        limit = max(out_arc, in_arc)
        best, best_i, best_j = -self.epsilon, 0, 0
        for lists, outgoing in ((self.successors[a], True),
                                (() if symmetric else self.predecessors[a], False)):
            for c in lists:
                arc = rows[a][c] if outgoing else rows[c][a]
                if arc >= limit:
                    break
                q = position[c]
                if q > p and outgoing:
                    candidates = ((p + 1, q), (p, q - 1))
                elif q < p and (symmetric or not outgoing):
                    candidates = ((q + 1, p), (q, p - 1))
                else:
                    continue
                for i, j in candidates:
                    if 1 <= i < j <= last:
                        before, first, end, after = tour[i - 1], tour[i], tour[j], tour[j + 1]
                        delta = (rows[before][end] + rows[first][after]
                                 - rows[before][first] - rows[end][after])
                        if not symmetric:
                            delta += (backward[j] - backward[i]) - (forward[j] - forward[i])
                        if delta < best:
                            best, best_i, best_j = delta, i, j
        if best_j:
            self._apply_reversal(best_i, best_j, best)
            return True
        return False

    def improve_or_opt(self, a: int) -> bool:
        """Best or-opt move of a segment that starts or ends at ``a`` to a place next to
        one of its neighbours; applied (and True) when it improves.  A candidate whose
        new arc already costs more than taking the segment out saves is skipped, the
        sorted lists' scan stopping there (a closure obeys the triangle inequality)."""
        state = self.state
        tour, position, rows = state.tour, state.position, state.rows
        predecessors, successors = self.predecessors, self.successors
        last = len(tour) - 2
        p = position[a]
        if p < 1 or p > last:
            return False
        best, best_move = -self.epsilon, None
        for length in OR_OPT_LENGTHS:
            for i in {p, p - length + 1}:  # the segments starting and ending at a
                j = i + length - 1
                if i < 1 or j > last:
                    continue
                before, head, tail, after = tour[i - 1], tour[i], tour[j], tour[j + 1]
                removal = rows[before][after] - rows[before][head] - rows[tail][after]
                gain = -removal
                if gain <= 0:
                    continue
                for c in predecessors[head]:  # c -> head: after c
                    arc = rows[c][head]
                    if arc >= gain:
                        break
                    gap = position[c]
                    if gap > last or i - 1 <= gap <= j:
                        continue
                    right = tour[gap + 1]
                    delta = removal + arc + rows[tail][right] - rows[c][right]
                    if delta < best:
                        best, best_move = delta, (i, j, gap, False)
                for c in successors[tail]:  # tail -> c: before c
                    arc = rows[tail][c]
                    if arc >= gain:
                        break
                    gap = position[c] - 1
                    if gap < 0 or i - 1 <= gap <= j:
                        continue
                    left = tour[gap]
                    delta = removal + rows[left][head] + arc - rows[left][c]
                    if delta < best:
                        best, best_move = delta, (i, j, gap, False)
                if length == 1:
                    continue
                inner = state.reversal_inner(i, j)
                reversed_gain = gain - inner
                for c in predecessors[tail]:  # c -> tail, reversed: after c
                    arc = rows[c][tail]
                    if arc >= reversed_gain:
                        break
                    gap = position[c]
                    if gap > last or i - 1 <= gap <= j:
                        continue
                    right = tour[gap + 1]
                    delta = removal + inner + arc + rows[head][right] - rows[c][right]
                    if delta < best:
                        best, best_move = delta, (i, j, gap, True)
                for c in successors[head]:  # head -> c, reversed: before c
                    arc = rows[head][c]
                    if arc >= reversed_gain:
                        break
                    gap = position[c] - 1
                    if gap < 0 or i - 1 <= gap <= j:
                        continue
                    left = tour[gap]
                    delta = removal + inner + rows[left][tail] + arc - rows[left][c]
                    if delta < best:
                        best, best_move = delta, (i, j, gap, True)
        if best_move is None:
            return False
        self._apply_move(*best_move, best)
        return True

    def _apply_move(self, i: int, j: int, gap: int, reversed_: bool, delta: float) -> None:
        """Queue the six terminals whose arcs the or-opt move changes, then make it."""
        tour = self.state.tour
        self.push((tour[i - 1], tour[j + 1], tour[gap], tour[gap + 1], tour[i], tour[j]))
        self.state.move(i, j, gap, reversed_, delta)
