"""Fast upper bounds: nearest neighbour, 2-opt and or-opt on the terminal matrix.

A good first incumbent is what makes the depth-first search cut early (thesis
§3.3.5, Table 3.7): these heuristics give one in milliseconds.  The 2-opt move is
the one of thesis Appendix B, Algorithm 8 (reverse ``order[i..j]``); because ``C``
may be asymmetric, the reversed segment's inner arcs are re-priced in their new
direction rather than assumed unchanged.  Moves are evaluated for all ``(i, j)`` at
once with numpy and the best improving one is applied, so ``k = 200`` converges in
well under a second.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from maneuver.budget import Deadline
from maneuver.problems.itinerary.paths.terminals import OrderSolution, order_cost

__all__ = ["nearest_neighbour_order", "nearest_neighbour_two_opt", "or_opt", "two_opt"]

#: An improvement must beat this fraction of the path cost (guards float ping-pong).
_RELATIVE_EPSILON = 1e-12


def nearest_neighbour_order(costs: np.ndarray) -> tuple[int, ...]:
    """Visit next the cheapest unvisited mandatory terminal, starting from 0."""
    k = costs.shape[0] - 2
    unvisited = np.ones(k + 2, dtype=bool)
    unvisited[[0, k + 1]] = False
    current, order = 0, []
    for _ in range(k):
        # among the unvisited only: when every one is out of reach (inf, directed
        # costs) the first is taken, never a visited terminal or the start
        row = np.where(unvisited, costs[current], np.inf)
        chosen = int(np.argmin(row))
        if not unvisited[chosen]:  # every unvisited one is at inf
            chosen = int(np.argmax(unvisited))
        current = chosen
        unvisited[current] = False
        order.append(current)
    return tuple(order)


def _threshold(costs: np.ndarray, sequence: np.ndarray) -> float:
    arcs = costs[sequence[:-1], sequence[1:]]
    total = float(arcs.sum())
    if not np.isfinite(total):  # an inf arc is counted apart
        total = float(arcs[np.isfinite(arcs)].sum())
    return -_RELATIVE_EPSILON * max(1.0, abs(total))


def _split(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``values`` (finite or ``+inf``) as (finite part, number of ``inf``): sums and
    differences of costs stay exact where ``inf - inf`` would give ``nan``
    (a directed closure has ``inf`` for the pairs that cannot reach each other)."""
    infinite = np.isinf(values)
    return np.where(infinite, 0.0, values), infinite.astype(np.int64)


def _combine(finite: np.ndarray, infinite: np.ndarray) -> np.ndarray:
    """A cost change from its parts: fewer ``inf`` arcs is ``-inf``, more is ``inf``."""
    return np.where(infinite < 0, -np.inf, np.where(infinite > 0, np.inf, finite))


def _best_two_opt_move(costs: np.ndarray, sequence: np.ndarray,
                       finite: bool = True) -> tuple[float, int, int]:
    """Best reversal of ``sequence[i..j]`` (``1 <= i < j <= k``): (delta, i, j).

    ``finite=False`` (``costs`` holds ``inf``) counts the ``inf`` arcs apart."""
    k = sequence.size - 2
    positions = np.arange(1, k + 1)
    i = positions[:, None]
    j = positions[None, :]
    before, first = sequence[i - 1], sequence[i]
    last, after = sequence[j], sequence[j + 1]
    forward = costs[sequence[:-1], sequence[1:]]  # arc t: sequence[t] -> sequence[t + 1]
    backward = costs[sequence[1:], sequence[:-1]]  # the same arc, reversed
    if finite:
        forward_prefix = np.concatenate(([0.0], np.cumsum(forward)))
        backward_prefix = np.concatenate(([0.0], np.cumsum(backward)))
        # inner arcs i..j-1 change direction; the two boundary arcs are replaced.
        inner = ((backward_prefix[j] - backward_prefix[i])
                 - (forward_prefix[j] - forward_prefix[i]))
        delta = (costs[before, last] + costs[first, after] - costs[before, first]
                 - costs[last, after] + inner)
    else:
        parts = [_split(values) for values in (
            forward, backward, costs[before, last], costs[first, after],
            costs[before, first], costs[last, after])]
        delta_parts = []
        for side in (0, 1):  # 0: finite parts, 1: inf counts
            forward_prefix = np.concatenate(([0], np.cumsum(parts[0][side])))
            backward_prefix = np.concatenate(([0], np.cumsum(parts[1][side])))
            inner = ((backward_prefix[j] - backward_prefix[i])
                     - (forward_prefix[j] - forward_prefix[i]))
            delta_parts.append(parts[2][side] + parts[3][side] - parts[4][side]
                               - parts[5][side] + inner)
        delta = _combine(*delta_parts)
    delta = np.where(j > i, delta, np.inf)
    flat = int(np.argmin(delta))
    row, column = divmod(flat, k)
    return float(delta.flat[flat]), row + 1, column + 1


def _descend(costs: np.ndarray, order: Sequence[int], deadline: Deadline | None,
             finite: bool | None, step: Callable[..., np.ndarray | None]) -> tuple[int, ...]:
    """Apply ``step(costs, sequence, finite, threshold)`` (the walk after the best
    improving move, ``None`` when no move gains more than the threshold) until it
    finds none or the deadline passes.  The walk is ``start, *order, dest``; the
    threshold is the smallest gain that counts; ``finite`` says whether ``costs``
    holds no ``inf`` (callers looping may pass it)."""
    sequence = np.array([0, *order, costs.shape[0] - 1], dtype=np.intp)
    if sequence.size < 4:
        return tuple(int(t) for t in order)
    if finite is None:
        finite = bool(np.isfinite(costs).all())
    threshold = _threshold(costs, sequence)
    while deadline is None or not deadline.expired():
        moved = step(costs, sequence, finite, threshold)
        if moved is None:
            break
        sequence = moved
    return tuple(int(t) for t in sequence[1:-1])


def _two_opt_step(costs: np.ndarray, sequence: np.ndarray, finite: bool,
                  threshold: float) -> np.ndarray | None:
    delta, i, j = _best_two_opt_move(costs, sequence, finite)
    if not delta < threshold:
        return None
    sequence[i:j + 1] = sequence[i:j + 1][::-1].copy()
    return sequence


def two_opt(costs: np.ndarray, order: Sequence[int],
            deadline: Deadline | None = None,
            finite: bool | None = None) -> tuple[int, ...]:
    """Apply improving segment reversals until none is left (Algorithm 8, Appendix B)."""
    return _descend(costs, order, deadline, finite, _two_opt_step)


def _best_or_opt_move(costs: np.ndarray, sequence: np.ndarray,
                      length: int, finite: bool = True) -> tuple[float, int, int]:
    """Best move of ``sequence[i..i+length-1]`` into gap ``g`` (between g and g + 1).

    ``finite=False`` (``costs`` holds ``inf``) counts the ``inf`` arcs apart."""
    k = sequence.size - 2
    starts = np.arange(1, k - length + 2)
    if starts.size == 0:
        return np.inf, 0, 0
    ends = starts + length - 1
    head, tail = sequence[starts], sequence[ends]
    before, after = sequence[starts - 1], sequence[ends + 1]
    gaps = np.arange(0, k + 1)
    left, right = sequence[gaps], sequence[gaps + 1]
    terms = (costs[before, after], costs[before, head], costs[tail, after],
             costs[left[None, :], head[:, None]], costs[tail[:, None], right[None, :]],
             costs[left, right])
    if finite:
        removal = terms[0] - terms[1] - terms[2]
        insertion = terms[3] + terms[4] - terms[5][None, :]
        delta = removal[:, None] + insertion
    else:
        parts = [_split(values) for values in terms]
        delta = _combine(*(
            (parts[0][side] - parts[1][side] - parts[2][side])[:, None]
            + parts[3][side] + parts[4][side] - parts[5][side][None, :]
            for side in (0, 1)))
    # a gap touching or inside the segment is not a move.
    touching = (gaps[None, :] >= starts[:, None] - 1) & (gaps[None, :] <= ends[:, None])
    delta = np.where(touching, np.inf, delta)
    flat = int(np.argmin(delta))
    row, column = divmod(flat, gaps.size)
    return float(delta.flat[flat]), int(starts[row]), int(gaps[column])


def _apply_or_opt(sequence: np.ndarray, start: int, length: int, gap: int) -> np.ndarray:
    segment = sequence[start:start + length]
    rest = np.concatenate((sequence[:start], sequence[start + length:]))
    insert_at = gap + 1 if gap < start else gap + 1 - length
    return np.concatenate((rest[:insert_at], segment, rest[insert_at:]))


def _or_opt_step(costs: np.ndarray, sequence: np.ndarray, finite: bool,
                 threshold: float) -> np.ndarray | None:
    delta, start, gap, length = min(
        ((*_best_or_opt_move(costs, sequence, length, finite), length)
         for length in (1, 2, 3)), key=lambda move: move[0])
    if not delta < threshold:
        return None
    return _apply_or_opt(sequence, start, length, gap)


def or_opt(costs: np.ndarray, order: Sequence[int],
           deadline: Deadline | None = None,
           finite: bool | None = None) -> tuple[int, ...]:
    """Move segments of 1 to 3 terminals elsewhere while that improves the cost."""
    return _descend(costs, order, deadline, finite, _or_opt_step)


def nearest_neighbour_two_opt(costs: np.ndarray,
                              deadline: Deadline | None = None) -> OrderSolution:
    """Nearest neighbour, then 2-opt and or-opt in turn until neither improves.

    The order is a local optimum for both neighbourhoods; it is proven optimal
    only when ``k <= 1`` (a single order exists).  ``bound`` is ``0.0``.
    """
    k = costs.shape[0] - 2
    order = nearest_neighbour_order(costs)
    cost = order_cost(costs, order)
    finite = bool(np.isfinite(costs).all())
    rounds = 0
    while k >= 2 and (deadline is None or not deadline.expired()):
        rounds += 1
        candidate = or_opt(costs, two_opt(costs, order, deadline, finite), deadline, finite)
        candidate_cost = order_cost(costs, candidate)
        if not candidate_cost < cost:
            break
        order, cost = candidate, candidate_cost
    proven = k <= 1
    return OrderSolution(order, cost, proven, cost if proven else 0.0, {"rounds": rounds})
