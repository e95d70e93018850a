"""Per-mission preparation shared by every itinerary solver.

The shortest paths come from :func:`~maneuver.problems.itinerary.paths.mission_paths.mission_paths`:
the cached all-pairs matrices on a small graph (never redone for a new mission on a
known graph; ARCHITECTURE: performance rules), single-source rows from the terminals
on a large one (``O(n·k)`` memory), computed within the solve's deadline.  The
per-mission work is then the small terminal cost matrix and the feasibility check.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np

from maneuver.batch import check_output_folder
from maneuver.budget import Deadline
from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.paths.mission_paths import mission_paths
from maneuver.problems.itinerary.paths.path_table import OutOfTime, PathTable
from maneuver.problems.itinerary.paths.reduction import check_feasible, terminal_costs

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

    ``paths`` is the all-pairs
    :class:`~maneuver.problems.itinerary.paths.shortest_paths.ShortestPaths`
    on a small graph and a
    :class:`~maneuver.problems.itinerary.paths.terminal_paths.TerminalPaths` (rows from the
    terminals only) on a large one: read it through the
    :class:`~maneuver.problems.itinerary.paths.path_table.PathTable` methods, never as a matrix.
    """

    mission: Mission | None
    paths: PathTable | None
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


def cache_directory() -> str | None:
    """``$MANEUVER_CACHE_DIR`` when set; a file there (or under a file) is refused in one
    line naming the variable, before any work."""
    configured = os.environ.get(CACHE_DIR_VARIABLE) or None
    if configured is not None:
        check_output_folder(configured, field=f"${CACHE_DIR_VARIABLE}")
    return configured


def prepare(mission: Mission, deadline: Deadline | None = None) -> PreparedMission:
    """Shortest paths, terminal matrix and feasibility of ``mission``.

    Raises :class:`~maneuver.problems.itinerary.paths.path_table.OutOfTime` when
    ``deadline`` passes before the terminals' shortest paths are computed (the
    solvers turn it into an ``unknown`` result).
    """
    started = time.perf_counter()
    cache_dir = cache_directory()
    try:
        paths = mission_paths(mission, deadline, cache_dir)
    except OutOfTime as stop:
        stop.seconds = time.perf_counter() - started
        raise
    terminals, costs = terminal_costs(mission, paths)
    reason = check_feasible(mission, paths, costs)
    return PreparedMission(mission, paths, terminals, costs, reason,
                           time.perf_counter() - started)
