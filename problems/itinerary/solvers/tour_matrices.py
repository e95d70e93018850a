"""Handing a start-to-destination order problem to a closed-tour TSP code (thesis §4.3).

Compiled TSP codes (fast-tsp, LKH-3, OR-Tools) take integer distances and solve
closed tours.  The terminal matrix becomes one: scaled to exact integers on its
decimal grid, every entry but the ``dest -> start`` edge raised by a constant larger
than any path, so that the best tour uses that edge, and the tour opened there is the
best path.  Used by the ``fast_tsp`` improver and by the reference columns of
``maneuver bench local-search``.
"""

from __future__ import annotations

import numpy as np

from maneuver.problems.itinerary.solvers.closure_milp import cost_granularity

__all__ = ["integer_costs", "open_path_matrix", "tour_to_path"]

#: Integer costs stay exact in int64 and float64 below this.
INTEGER_LIMIT = 2**52


def integer_costs(costs: np.ndarray) -> np.ndarray | None:
    """``costs`` scaled to exact integers, or ``None`` when that cannot be done (an
    infinite entry, a negative one, no decimal grid, too large)."""
    if not np.isfinite(costs).all() or (costs < 0).any():
        return None
    step = cost_granularity(costs)
    if step == 0.0:
        return None
    scaled = np.rint(costs / step)
    if float(scaled.max(initial=0.0)) * costs.shape[0] ** 2 >= INTEGER_LIMIT:
        return None
    return scaled.astype(np.int64)


def open_path_matrix(scaled: np.ndarray) -> np.ndarray:
    """The closed-tour matrix whose best tour, opened at ``dest -> start``, is the best
    path: that edge costs 0 and every other one gets a constant above any path (on a
    symmetric matrix both directions of the edge are free, which keeps it symmetric)."""
    size = scaled.shape[0]
    big = int(scaled.max(initial=0)) * size + 1
    matrix = scaled + big
    np.fill_diagonal(matrix, 0)
    matrix[size - 1, 0] = 0
    if np.array_equal(scaled, scaled.T):
        matrix[0, size - 1] = 0
    return matrix


def tour_to_path(tour: list[int], dest: int) -> list[int]:
    """The cyclic ``tour`` (a closing repeat of its first node allowed) opened at the
    free ``dest -> start`` edge: ``[0, ..., dest]``."""
    cycle = list(tour[:-1]) if len(tour) > 1 and tour[0] == tour[-1] else list(tour)
    at = cycle.index(0)
    cycle = cycle[at:] + cycle[:at]
    if len(cycle) > 2 and cycle[1] == dest:  # walked the free edge first: read backwards
        cycle = [0, *cycle[1:][::-1]]
    if cycle[-1] != dest:
        raise RuntimeError("the tour does not use the free dest -> start edge")
    return cycle
