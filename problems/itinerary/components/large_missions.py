"""Missions whose terminal matrix does not fit the budget: the order searched on
candidate legs, the walk priced exactly, the bound from the graph's regions.

The default solver ``auto`` reads the terminal matrix of thesis §3.3.4, one Dijkstra
row per terminal.  With thousands of terminals on a large graph those rows alone
outlast the budget (docs/benchmarks.md, "Past the thesis' sizes"), so where
:func:`~maneuver.problems.itinerary.paths.mission_paths.matrix_seconds` says they would
take more than a share of it (:func:`wants_candidate_legs`), the solve goes:

1. **legs** (:mod:`~maneuver.problems.itinerary.paths.candidate_legs`): one
   multi-source Dijkstra for the terminals' regions, then radius-limited rows giving
   the exact cost and walk of every terminal's nearest terminals and region
   neighbours;
2. **order**: fast-tsp (the stack's ``fast_tsp`` component, its ``tour_of_matrix``) on an
   integer matrix holding the scaled exact cost of every candidate leg and, for every
   other pair, an estimate that makes it unattractive but finite
   (:func:`_fill_rows`): the straight-line distance times the largest
   graph-to-straight ratio of any candidate leg where the graph has positions, else
   the shorter detour through one of a few landmark terminals (a true upper bound);
   ``(k + 2)²`` 16-bit entries (50 MB at 5,000 terminals), never a float matrix;
3. **price**: every leg of the order gets its exact cost, from the candidates or from
   a Dijkstra row run for it (``stats["on_demand_legs"]``); the walk is the legs'
   shortest paths and the reported cost is that walk's (checked against its edges
   by :func:`~maneuver.problems.itinerary.results.path_result`);
4. **bound**: the Held-Karp ascent of
   :mod:`~maneuver.problems.itinerary.solvers.region_bound`, steered on the candidate
   legs' spanning trees and priced by the regions' (one multi-source Dijkstra): a
   certified lower bound without the matrix.

Only on undirected graphs, without route constraints, with distinct terminals; the
exact solvers never run on these legs (they read the full matrix of
:func:`~maneuver.problems.itinerary.paths.prepared.prepare`).
"""

from __future__ import annotations

import itertools
import math
import time
from typing import Any, Protocol

import numpy as np
from scipy.sparse.csgraph import connected_components, dijkstra

from maneuver.budget import Budget, Deadline
from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.paths.candidate_legs import (
    CandidatePaths,
    candidate_legs,
    terminal_regions,
)
from maneuver.problems.itinerary.paths.mission_paths import matrix_seconds
from maneuver.problems.itinerary.paths.prepared import PreparedMission
from maneuver.problems.itinerary.paths.reduction import terminal_nodes
from maneuver.problems.itinerary.results import infeasible_result, path_result
from maneuver.problems.itinerary.solvers.region_bound import region_held_karp_bound
from maneuver.problems.itinerary.solvers.tour_matrices import UINT16_LIMIT, tour_to_path
from maneuver.protocols import SolveContextLike
from maneuver.result import Result

__all__ = ["TourOrderer", "solve_on_candidates", "wants_candidate_legs"]

#: Share of what is left after the legs that fast-tsp gets; the bound gets the rest
#: less :data:`FINISH_SECONDS_PER_TERMINAL` per terminal for the result (its walk
#: checked edge by edge) and the output.
SEARCH_SHARE = 0.85
FINISH_SECONDS_PER_TERMINAL = 3e-4
#: Most terminals this way takes: its 16-bit matrix holds ``(k + 2)²`` entries
#: (512 MB here) and fast-tsp's units shrink with the count (:func:`_order_matrix`).
MOST_TERMINALS = 16384
#: Landmark terminals of the upper-bound estimate on a graph without positions.
LANDMARKS = 8
#: Rows of the integer matrix filled at a time (float work arrays of this many rows).
FILL_ROWS = 256


def wants_candidate_legs(mission: Mission, deadline: Deadline, smallest: int,
                         share: float) -> bool:
    """Whether the terminal matrix would take more than ``share`` of the remaining
    budget (a few of its rows timed): from ``smallest`` mandatory terminals on (up to
    :data:`MOST_TERMINALS` terminals), with a time limit, on an undirected graph,
    without route constraints or repeated terminals (the module docstring)."""
    graph = mission.routing_graph
    terminals = terminal_nodes(mission)
    if not smallest <= terminals.size - 2 <= MOST_TERMINALS - 2 or graph.directed \
            or mission.constraints or np.unique(terminals).size != terminals.size:
        return False
    remaining = deadline.remaining()
    if not math.isfinite(remaining):
        return False
    return matrix_seconds(mission, deadline) > share * remaining


def _order_matrix(paths: CandidatePaths) -> tuple[np.ndarray, float]:
    """The closed-tour matrix fast-tsp reads (16-bit; module docstring, 2.), and its
    scale: the free ``dest -> start`` edge at 0, every other entry raised by a
    constant above ``d(start, dest)`` so that the best tour takes it."""
    count = paths.terminals.size
    fill, largest = _fill_rows(paths)
    ends = paths.legs.cost(0, count - 1)
    ends = float(fill(np.array([0]))[0, -1]) if ends is None else ends
    ends = min(ends, largest)
    # two units of slack: float32 rounding must never carry an entry past the range
    scale = (UINT16_LIMIT - count - 4) / max(largest + ends, 1e-12)
    big = int(np.rint(ends * scale)) + count + 1
    matrix = np.empty((count, count), dtype=np.uint16)
    legs = paths.legs
    tails = np.repeat(np.arange(count), np.diff(legs.indptr))
    for lo in range(0, count, FILL_ROWS):
        hi = min(count, lo + FILL_ROWS)
        block = fill(np.arange(lo, hi))  # float32: the 16-bit units need no more
        block *= np.float32(scale)
        np.minimum(block, np.float32(largest * scale), out=block)
        at = slice(legs.indptr[lo], legs.indptr[hi])
        block[tails[at] - lo, legs.heads[at]] = legs.costs[at] * scale
        block += np.float32(big + 0.5)  # rounded to the nearest unit by the cast
        matrix[lo:hi] = block
    np.fill_diagonal(matrix, 0)
    matrix[0, count - 1] = matrix[count - 1, 0] = 0
    return matrix, scale


def _fill_rows(paths: CandidatePaths) -> tuple[Any, float]:
    """A function giving the estimated costs of some rows of terminals to every
    terminal (a new ``float32`` array), and the largest value it gives (module
    docstring, 2.)."""
    legs = paths.legs
    tails = np.repeat(np.arange(paths.terminals.size), np.diff(legs.indptr))
    positions = paths.graph.positions
    if positions is not None:
        points = positions[paths.terminals]
        straight = np.hypot(*(points[tails] - points[legs.heads]).T)
        ratio = float(np.max(legs.costs[straight > 0] / straight[straight > 0],
                             initial=1.0))
        span = float(np.hypot(*(points.max(axis=0) - points.min(axis=0))))
        xs, ys = points[:, 0].astype(np.float32), points[:, 1].astype(np.float32)

        def by_position(rows: np.ndarray) -> np.ndarray:
            block = np.hypot(xs[rows, None] - xs[None, :], ys[rows, None] - ys[None, :])
            block *= np.float32(ratio)
            return block

        return by_position, max(ratio * span, float(legs.costs.max(initial=0.0)))
    step = max(1, paths.terminals.size // LANDMARKS)
    landmarks = paths.terminals[::step][:LANDMARKS]
    through = dijkstra(paths.graph.adjacency_matrix(), directed=True,
                       indices=landmarks)[:, paths.terminals].astype(np.float32)

    def by_landmark(rows: np.ndarray) -> np.ndarray:
        block = through[0, rows, None] + through[0, None, :]
        for row in through[1:]:
            np.minimum(block, row[rows, None] + row[None, :], out=block)
        return block

    return by_landmark, 2.0 * float(through.max(initial=0.0))


def _open_order(tour: list[int], matrix: np.ndarray) -> list[int]:
    """fast-tsp's cycle as the terminal path ``0 .. t - 1``: opened at the free edge,
    or, when the tour avoids it, the cheaper reading (in ``matrix``) of the cycle
    with the part after the destination reversed."""
    dest = matrix.shape[0] - 1
    try:
        return tour_to_path(tour, dest)
    except RuntimeError:
        pass
    at = tour.index(0)
    cycle = tour[at:] + tour[:at]
    best, best_cost = None, math.inf
    for oriented in (cycle, [0, *cycle[1:][::-1]]):
        where = oriented.index(dest)
        path = [*oriented[:where], *oriented[where + 1:][::-1], dest]
        cost = float(matrix[path[:-1], path[1:]].astype(np.int64).sum())
        if cost < best_cost:
            best, best_cost = path, cost
    assert best is not None
    return best


def _priced(paths: CandidatePaths, order: list[int]) -> tuple[float, int]:
    """The exact cost of the terminal path ``order`` and how many of its legs were no
    candidate (their rows run now, :meth:`CandidatePaths.row`)."""
    total, missing = 0.0, 0
    for a, b in itertools.pairwise(order):
        cost = paths.legs.cost(a, b)
        if cost is None:
            missing += 1
            cost = float(paths.row(int(paths.terminals[a]))[0][paths.terminals[b]])
        total += cost
    return total, missing


def _prepared(mission: Mission, paths: CandidatePaths | None, terminals: np.ndarray,
              seconds: float, reason: str | None = None) -> PreparedMission:
    """What the results read of a preparation: the mission, its table, the seconds.
    The terminal matrix is left empty on purpose: nothing here may read it."""
    return PreparedMission(mission, paths, terminals, np.empty((0, 0)), reason, seconds)


def _connected(mission: Mission, terminals: np.ndarray) -> bool:
    """Whether every terminal lies in one component (an undirected walk exists)."""
    _, labels = connected_components(mission.routing_graph.adjacency_matrix(),
                                     directed=False)
    return bool(np.unique(labels[terminals]).size == 1)


class TourOrderer(Protocol):
    """A stack heuristic that orders a closed-tour matrix of 16-bit entries (the
    ``fast_tsp`` component): the tour, a permutation of the matrix's rows."""

    def tour_of_matrix(self, matrix: np.ndarray, seconds: float) -> list[int]: ...


def solve_on_candidates(mission: Mission, context: SolveContextLike,
                        orderer: TourOrderer) -> Result:
    """The whole solve of the module docstring within ``context.deadline``, the order
    searched by ``orderer``."""
    started = time.perf_counter()
    graph, deadline = mission.routing_graph, context.deadline
    terminals = terminal_nodes(mission)
    if not _connected(mission, terminals):
        return infeasible_result(_prepared(
            mission, None, terminals, time.perf_counter() - started,
            "some mandatory node, the start or the destination cannot reach the others"))
    regions = terminal_regions(graph, terminals)
    paths = candidate_legs(graph, terminals, regions, deadline)
    matrix, scale = _order_matrix(paths)
    prepare_seconds = time.perf_counter() - started
    searched = time.perf_counter()
    order = _searched_order(matrix, deadline, orderer)
    cost, missing = _priced(paths, order)
    walk = paths.walk([int(terminals[t]) for t in order])
    search_seconds = time.perf_counter() - searched
    context.report_incumbent(cost, "fast_tsp")
    bounding = time.perf_counter()
    finish = FINISH_SECONDS_PER_TERMINAL * terminals.size
    bound = region_held_karp_bound(
        graph, terminals, cost,
        Budget(time_limit=max(1e-3, deadline.remaining() - finish)).start(), regions,
        paths.legs)
    stats: dict[str, Any] = {
        "chosen_solver": "candidates_fast_tsp", "table": "candidates",
        "candidate_legs": paths.legs.count // 2, "on_demand_legs": missing,
        "matrix_scale": scale, "search_seconds": search_seconds,
        "bound_seconds": time.perf_counter() - bounding, "lagrangian_stats": bound.stats}
    return path_result(_prepared(mission, paths, terminals, prepare_seconds), walk,
                       proven=False, bound=min(bound.bound, cost), stats=stats,
                       solver_cost=cost)


def _searched_order(matrix: np.ndarray, deadline: Deadline,
                    orderer: TourOrderer) -> list[int]:
    """``orderer``'s order on ``matrix`` within :data:`SEARCH_SHARE` of what the
    deadline leaves after the walk, the bound's first steps and the result."""
    count = matrix.shape[0]
    usable = deadline.remaining() - 2 * FINISH_SECONDS_PER_TERMINAL * count
    tour = orderer.tour_of_matrix(matrix, max(0.01, SEARCH_SHARE * usable))
    if sorted(tour) != list(range(count)):
        raise RuntimeError("the order search returned no tour of every terminal")
    return _open_order(tour, matrix)
