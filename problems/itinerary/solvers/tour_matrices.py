"""Handing a start-to-destination order problem to a closed-tour TSP code (thesis §4.3).

Compiled TSP codes (fast-tsp, LKH-3, OR-Tools) take integer distances and solve
closed tours.  The terminal matrix becomes one: scaled to exact integers on its
decimal grid, every entry but the ``dest -> start`` edge raised by a constant large
enough that the best tour uses that edge, and the tour opened there is the best
path.  Used by the reference columns of ``maneuver bench local-search``.

fast-tsp takes 16-bit distances only (``0..65535``), where exact integers rarely
fit: :func:`bounded_tour_matrix` scales the matrix into that range instead (the
answer is then re-priced in the true costs and polished by the exact-cost local
search), and refuses when the scaling would blur the costs too much.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maneuver.problems.itinerary.paths.terminals import order_cost
from maneuver.problems.itinerary.solvers.closure_milp import cost_granularity

__all__ = [
    "BoundedTourMatrix",
    "bounded_tour_matrix",
    "cycle_to_path",
    "integer_costs",
    "open_path_matrix",
    "tour_to_path",
    "typical_edge_cost",
]

#: Integer costs stay exact in int64 and float64 below this.
INTEGER_LIMIT = 2**52

#: The largest distance fast-tsp accepts (unsigned 16 bits).
UINT16_LIMIT = 65535

#: A typical tour edge must scale to at least this many units: below it, rounding
#: moves each edge by more than 1.5% and the compiled search optimises noise.
MIN_RESOLUTION = 32.0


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
    big = int(scaled.max(initial=0)) * scaled.shape[0] + 1
    return _with_free_edge(scaled, big, both_ways=np.array_equal(scaled, scaled.T))


def _with_free_edge(units: np.ndarray, big: int, *, both_ways: bool = True) -> np.ndarray:
    """``units + big`` with a zero diagonal and a free ``dest -> start`` edge (both
    directions when ``both_ways``): the closed-tour form of an open path."""
    size = units.shape[0]
    matrix = units.astype(np.int64) + big
    np.fill_diagonal(matrix, 0)
    matrix[size - 1, 0] = 0
    if both_ways:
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


def cycle_to_path(tour: list[int], dest: int, costs: np.ndarray) -> list[int]:
    """The cyclic ``tour`` as a start-to-``dest`` path (``dest``: the last terminal of
    ``costs``): opened at the free edge when
    the tour uses it, else by the construction of :func:`bounded_tour_matrix` (drop
    an edge at the start, reverse the part after ``dest``), the cheaper of the two
    orientations in ``costs``.  Always a path through every node once."""
    try:
        return tour_to_path(tour, dest)
    except RuntimeError:
        pass
    cycle = list(tour[:-1]) if len(tour) > 1 and tour[0] == tour[-1] else list(tour)
    at = cycle.index(0)
    cycle = cycle[at:] + cycle[:at]
    best: list[int] | None = None
    for oriented in (cycle, [0, *cycle[1:][::-1]]):
        where = oriented.index(dest)
        path = [*oriented[:where], *oriented[where + 1:][::-1], dest]
        if best is None or order_cost(costs, path[1:-1]) < order_cost(costs, best[1:-1]):
            best = path
    assert best is not None
    return best


@dataclass(frozen=True)
class BoundedTourMatrix:
    """A closed-tour matrix in ``0..limit`` (``matrix``) and the factor the costs were
    multiplied by (``scale``), or why none was made (``reason``, ``matrix`` None)."""

    matrix: np.ndarray | None
    scale: float
    reason: str = ""


def bounded_tour_matrix(costs: np.ndarray, limit: int = UINT16_LIMIT) -> BoundedTourMatrix:
    """The closed-tour matrix of the symmetric metric ``costs``, scaled so that every
    entry fits in ``0..limit``.

    The forcing constant only has to exceed ``d(start, dest)``: on a metric matrix any
    closed tour ``H`` opens into a start-to-destination path of cost at most
    ``H + d(start, dest)`` (drop an edge at the start, reverse the part after the
    destination; two triangle inequalities), so a tour through the free
    ``dest -> start`` edge, which pays the constant once less, is the cheapest.  The
    constant is therefore about one cost of the matrix, not a whole path: the 16 bits
    go to the costs themselves.  Rounding moves a tour of ``size`` edges by at most
    ``size / 2`` units, which the constant's slack covers.  A tour that still avoids
    the free edge (a heuristic's local optimum) is opened by :func:`cycle_to_path`.
    Refused (``matrix`` None, with the reason) when the costs are not finite,
    non-negative and symmetric, or when a typical tour edge (the median cost to a
    nearest neighbour) would get fewer than :data:`MIN_RESOLUTION` units.
    """
    costs = np.asarray(costs, dtype=np.float64)
    size = costs.shape[0]
    if not np.isfinite(costs).all() or (costs < 0).any():
        return BoundedTourMatrix(None, 0.0, "infinite or negative costs")
    if not np.allclose(costs, costs.T, rtol=1e-12, atol=0.0):
        return BoundedTourMatrix(None, 0.0, "asymmetric costs")
    symmetric = (costs + costs.T) / 2.0
    largest = float(symmetric.max(initial=0.0))
    if largest == 0.0:
        return BoundedTourMatrix(np.zeros((size, size), dtype=np.int64), 1.0)
    exact = _exact_tour_matrix(symmetric, limit)
    if exact is not None:
        return exact
    ends = float(symmetric[0, size - 1])
    scale = (limit - size - 2) / (largest + ends)
    typical = typical_edge_cost(symmetric)
    if scale <= 0 or typical * scale < MIN_RESOLUTION:
        ratio = (largest + ends) / typical if typical > 0 else math.inf
        return BoundedTourMatrix(None, 0.0, f"cost ratio {ratio:.3g} too large for "
                                            f"{limit + 1} integer levels")
    matrix = _with_free_edge(np.rint(symmetric * scale), int(np.rint(ends * scale))
                             + size + 1)
    if int(matrix.max()) > limit:  # pragma: no cover - the scale leaves the slack
        return BoundedTourMatrix(None, 0.0, "scaled costs exceed the integer range")
    return BoundedTourMatrix(matrix, scale)


def typical_edge_cost(symmetric: np.ndarray) -> float:
    """The median cost from a node to its nearest other node: what a good tour's
    edges cost, the unit the scaling must resolve (0.0 when every cost is 0)."""
    size = symmetric.shape[0]
    if size < 2:
        return 0.0
    nearest = np.where(np.eye(size, dtype=bool), np.inf, symmetric).min(axis=1)
    positive = nearest[nearest > 0]
    return float(np.median(positive)) if positive.size else 0.0


def _exact_tour_matrix(symmetric: np.ndarray, limit: int) -> BoundedTourMatrix | None:
    """The closed-tour matrix on the costs' own integer grid when it fits ``limit``
    (integer weights of a few hundred units, the thesis' 1-100): no rounding at all,
    so fast-tsp optimises the true costs.  ``None`` when it does not fit."""
    step = cost_granularity(symmetric)  # every cost a multiple of it, or 0.0
    if step == 0.0:
        return None
    units = np.rint(symmetric / step)
    big = int(units[0, -1]) + 1
    if float(units.max(initial=0.0)) + big > limit:
        return None
    return BoundedTourMatrix(_with_free_edge(units, big), 1.0 / step)

