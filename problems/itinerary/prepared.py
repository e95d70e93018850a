"""Per-mission preparation shared by every itinerary solver.

The per-graph work (all-pairs shortest paths) comes from the cache of
:mod:`maneuver.problems.itinerary.shortest_paths` and is never redone for a new
mission on a known graph (ARCHITECTURE: performance rules); the per-mission work is
the small terminal cost matrix and the feasibility check.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np

from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.reduction import check_feasible, terminal_costs
from maneuver.problems.itinerary.shortest_paths import ShortestPaths, shortest_paths

#: Environment variable naming a folder where shortest-path tables are cached on disk.
CACHE_DIR_VARIABLE = "MANEUVER_CACHE_DIR"


@dataclass
class PreparedMission:
    """A mission with its shortest paths, terminals and terminal cost matrix.

    What bounds and heuristics receive in ``prepare`` (thesis §3.3.4: the search runs
    on the terminal matrix ``C``).  :meth:`of_terminal_costs` builds one from a
    matrix alone (``mission`` and ``paths`` are then ``None``): for components that
    read only ``C``, their conformance tests, and problems that reuse the ordering
    solvers on matrices of their own; a component that needs the graph refuses it.
    """

    mission: Mission | None
    paths: ShortestPaths | None
    terminals: np.ndarray
    costs: np.ndarray
    infeasible_reason: str | None
    prepare_seconds: float

    @property
    def k(self) -> int:
        """Number of required mandatory nodes."""
        return int(self.terminals.size - 2)

    @classmethod
    def of_terminal_costs(cls, costs: np.ndarray) -> PreparedMission:
        """A preparation given by its terminal matrix only (start 0, mandatory terminals
        ``1..k``, destination ``k + 1``)."""
        matrix = np.asarray(costs, dtype=np.float64)
        if matrix.ndim != 2 or matrix.shape[0] != matrix.shape[1] or matrix.shape[0] < 2:
            raise ValueError(f"expected a square matrix of side >= 2, got {matrix.shape}")
        return cls(None, None, np.arange(matrix.shape[0]), matrix, None, 0.0)


def prepare(mission: Mission) -> PreparedMission:
    """Shortest paths (cached per graph), terminal matrix and feasibility of ``mission``."""
    started = time.perf_counter()
    cache_dir = os.environ.get(CACHE_DIR_VARIABLE) or None
    paths = shortest_paths(mission.graph, cache_dir=cache_dir)
    reason = check_feasible(mission, paths)
    terminals, costs = terminal_costs(mission, paths)
    return PreparedMission(mission, paths, terminals, costs, reason,
                           time.perf_counter() - started)
