"""A small MILP backend around HiGHS (``highspy``), built from numpy arrays.

Why a wrapper at all: the solvers of this project (the closure MILP of thesis
§3.3.4, the flow model of §3.2.1.2) build models in bulk, solve them under a
:class:`~maneuver.budget.Deadline`, add rows between solves (cutting-plane loops)
and read primal values, reduced costs and the MIP dual bound back as arrays.
``highspy`` offers all of that, but with positional C-style signatures, options
that answer ``(status, value)`` pairs and a copyright banner on first use.  This
module hides those details behind :class:`HighsModel`, an implementation of the
backend-neutral :class:`~maneuver.plugins.backends.milp.MilpModel` interface, and
:class:`HighsBackend`, the ``highs`` backend component (capabilities ``milp`` and
``lp_duals``).  It knows nothing of graphs or of any problem: columns and rows are
plain indices.  :class:`MilpStatus` and :class:`MilpSolution` live in
:mod:`~maneuver.plugins.backends.milp` and are re-exported here.

The model object is kept across solves, so HiGHS re-solves from its last basis
(dual simplex warm start) after rows are added.

Ctrl-C stops a solve: called from the main thread, ``Highs.run()`` runs on a
solver thread (:func:`~maneuver.plugins.backends.interrupts.run_interruptibly`),
HiGHS polls a stop flag through its simplex, IPM and MIP interrupt callbacks, and
``KeyboardInterrupt`` is raised once it has returned; the model stays usable.
"""

from __future__ import annotations

import importlib.util
import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from maneuver.budget import Deadline
from maneuver.plugins.backends.interrupts import (
    SolveInterrupt,
    interruptible_here,
    run_interruptibly,
)
from maneuver.plugins.backends.milp import ArrayMilpModel, MilpSolution, MilpStatus
from maneuver.plugins.backends.plugin import HIGHS_MODULES, LP_DUALS, MILP
from maneuver.plugins.backends.quiet import native_output_silenced

__all__ = ["HighsBackend", "HighsModel", "HighsOptions", "MilpSolution", "MilpStatus",
           "require"]

REQUIRED_MODULES: tuple[str, ...] = HIGHS_MODULES
"""Modules this backend imports (checked with :func:`importlib.util.find_spec`)."""

AVAILABLE: bool = importlib.util.find_spec("highspy") is not None
"""Whether ``highspy`` can be imported here."""

EXTRA: str | None = None
"""``highspy`` is a core dependency: no extra installs it."""

INF = math.inf


def require() -> None:
    """Raise ``ImportError`` with the install hint when ``highspy`` is missing."""
    if not AVAILABLE:
        raise ImportError("the HiGHS backend needs highspy: pip install highspy")


def _new_highs() -> Any:
    """A silent ``highspy.Highs``: created with the output descriptors silenced (some
    versions print their banner there) and with every logging option off."""
    require()
    import highspy

    with native_output_silenced():
        solver = highspy.Highs()
        solver.setOptionValue("output_flag", False)
        solver.setOptionValue("log_to_console", False)
    return solver


@dataclass(frozen=True)
class HighsOptions:
    """Options of the HiGHS MILP backend (none yet: HiGHS' thread pool is global to a
    process, so a per-stack thread count could not be honoured)."""


class HighsBackend:
    """The ``highs`` backend component: a factory of :class:`HighsModel` objects.

    It offers :data:`~maneuver.plugins.backends.milp.MILP` and
    :data:`~maneuver.plugins.backends.milp.LP_DUALS` (HiGHS' simplex returns both
    duals, already in the interface's sign convention).
    """

    name = "highs"
    capabilities: tuple[str, ...] = (MILP, LP_DUALS)

    def __init__(self, options: HighsOptions | None = None) -> None:
        self.options = options or HighsOptions()

    def new_model(self) -> HighsModel:
        """An empty HiGHS model."""
        return HighsModel()

    def __repr__(self) -> str:
        return f"HighsBackend({self.options!r})"


class HighsModel(ArrayMilpModel):
    """A minimisation MILP held by one HiGHS instance.

    Columns and rows are added in bulk and addressed by integer index.  The
    integrality of each column is remembered here and handed to HiGHS only for
    integer solves, so the same model can be solved as an LP (with duals and a
    warm basis) and then as a MIP.
    """

    def __init__(self, *, threads: int | None = None, options: dict[str, Any] | None = None):
        super().__init__()
        self._highs = _new_highs()
        self._solver_integer: np.ndarray | None = None
        self._abandoned = False
        if threads is not None:
            self.set_option("threads", int(threads))
        for name, value in (options or {}).items():
            self.set_option(name, value)

    # -- building: the primitives of ArrayMilpModel ------------------------------

    def _append_columns(self, costs: np.ndarray, lowers: np.ndarray,
                        uppers: np.ndarray) -> None:
        empty = np.zeros(0, dtype=np.int32)
        self._check(
            self._highs.addCols(costs.size, costs, lowers, uppers, 0, empty, empty,
                                np.zeros(0)),
            "addCols",
        )

    def _append_rows(self, lowers: np.ndarray, uppers: np.ndarray, starts: np.ndarray,
                     indices: np.ndarray, values: np.ndarray) -> None:
        # ``starts`` has one entry per row, as HiGHS expects
        self._check(
            self._highs.addRows(starts.size, lowers, uppers, indices.size, starts, indices,
                                values),
            "addRows",
        )

    def _change_bounds(self, columns: np.ndarray, lowers: np.ndarray,
                       uppers: np.ndarray) -> None:
        self._check(self._highs.changeColsBounds(columns.size, columns, lowers, uppers),
                    "changeColsBounds")

    def set_option(self, name: str, value: Any) -> None:
        """Set a HiGHS option by name (raises ``ValueError`` on an unknown one)."""
        status = self._highs.setOptionValue(name, value)
        if int(status) != 0:
            raise ValueError(f"HiGHS refused option {name}={value!r}")

    # -- solving --------------------------------------------------------------

    def solve(self, deadline: Deadline | None = None, relax: bool = False, *,
              gap: float | None = 0.0, cutoff: float | None = None) -> MilpSolution:
        """Solve under ``deadline``; ``relax`` ignores integrality (an LP).

        ``gap`` is HiGHS' ``mip_rel_gap`` (``0`` for proofs of optimality);
        ``cutoff`` passes ``objective_bound``: solutions not better than it are
        pruned, and :attr:`MilpStatus.OBJECTIVE_BOUND` (or ``INFEASIBLE``) says
        none exists.  Ctrl-C in the main thread stops HiGHS and raises
        ``KeyboardInterrupt`` (see :meth:`_run`).
        """
        if self._abandoned:
            raise RuntimeError("this HiGHS model was still solving when an interrupt gave "
                               "up waiting for it; build a new model")
        started = time.perf_counter()
        if deadline is not None:
            remaining = deadline.remaining()
            if remaining <= 0:
                return MilpSolution(MilpStatus.TIME_LIMIT, math.nan, -INF, None, 0.0)
            self.set_option("time_limit", float(remaining) if math.isfinite(remaining) else INF)
        else:
            self.set_option("time_limit", INF)
        is_mip = bool(self._integer.any()) and not relax
        self._push_integrality(is_mip)
        if gap is not None:
            self.set_option("mip_rel_gap", float(gap))
        self.set_option("objective_bound", float(cutoff) if cutoff is not None else INF)
        self._run()
        if deadline is not None and self._stopped_by_stale_clock(deadline, started):
            # HiGHS 1.16: the first run after a MIP may measure its time limit on a
            # clock that still counts the MIP; the limit is then restated on that clock.
            self.set_option("time_limit", float(self._highs.getRunTime())
                            + deadline.remaining())
            self._run()
        return self._read_back(is_mip, time.perf_counter() - started, cutoff)

    def _stopped_by_stale_clock(self, deadline: Deadline, started: float) -> bool:
        """The run stopped on its time limit with budget left (a stale clock)."""
        import highspy

        if self._highs.getModelStatus() != highspy.HighsModelStatus.kTimeLimit:
            return False
        used = time.perf_counter() - started
        remaining = deadline.remaining()
        return math.isfinite(remaining) and remaining > used

    def _run(self) -> None:
        """``Highs.run()``, stopped by Ctrl-C when called from the main thread.

        There the run happens on the solver thread of
        :mod:`~maneuver.plugins.backends.interrupts` with a
        :class:`~maneuver.plugins.backends.interrupts.SolveInterrupt` attached:
        Ctrl-C makes HiGHS return (status ``Interrupted``, the model intact, the
        next solve starts afresh) and the ``KeyboardInterrupt`` is re-raised here.
        Elsewhere no signal can reach the caller, so ``run()`` is called directly,
        with no callback to poll.  Either way the output descriptors are silenced
        for the call (:func:`~maneuver.plugins.backends.quiet.native_output_silenced`).
        """
        with native_output_silenced():
            self._run_native()

    def _run_native(self) -> None:
        if not interruptible_here():
            self._highs.run()
            return
        interrupt = SolveInterrupt()
        interrupt.attach(self._highs)
        finished = threading.Event()

        def work() -> None:
            try:
                self._highs.run()
            finally:
                interrupt.detach()
                finished.set()

        try:
            run_interruptibly(work, interrupt)
        except BaseException:
            if not finished.is_set():  # abandoned, still running: never touch it again
                self._abandoned = True
            raise

    def _push_integrality(self, is_mip: bool) -> None:
        count = self._integer.size
        wanted = self._integer if is_mip else np.zeros(count, dtype=bool)
        current = self._solver_integer
        if current is not None and current.size == count and np.array_equal(current, wanted):
            return
        if count:
            self._check(
                self._highs.changeColsIntegrality(
                    count, np.arange(count, dtype=np.int32), wanted.astype(np.uint8)
                ),
                "changeColsIntegrality",
            )
        self._solver_integer = wanted.copy()

    def _read_back(self, is_mip: bool, seconds: float, cutoff: float | None) -> MilpSolution:
        import highspy

        model_status = self._highs.getModelStatus()
        info = self._highs.getInfo()
        status_map = {
            highspy.HighsModelStatus.kOptimal: MilpStatus.OPTIMAL,
            highspy.HighsModelStatus.kInfeasible: MilpStatus.INFEASIBLE,
            highspy.HighsModelStatus.kUnbounded: MilpStatus.UNBOUNDED,
            highspy.HighsModelStatus.kUnboundedOrInfeasible: MilpStatus.INFEASIBLE_OR_UNBOUNDED,
            highspy.HighsModelStatus.kTimeLimit: MilpStatus.TIME_LIMIT,
            highspy.HighsModelStatus.kObjectiveBound: MilpStatus.OBJECTIVE_BOUND,
            highspy.HighsModelStatus.kIterationLimit: MilpStatus.OTHER_LIMIT,
            highspy.HighsModelStatus.kSolutionLimit: MilpStatus.OTHER_LIMIT,
            highspy.HighsModelStatus.kInterrupt: MilpStatus.OTHER_LIMIT,
            highspy.HighsModelStatus.kMemoryLimit: MilpStatus.OTHER_LIMIT,
            highspy.HighsModelStatus.kModelEmpty: MilpStatus.OPTIMAL,
        }
        status = status_map.get(model_status, MilpStatus.ERROR)
        has_primal = int(info.primal_solution_status) == 2  # kSolutionStatusFeasible
        if model_status == highspy.HighsModelStatus.kModelEmpty:
            has_primal = True
        values = None
        reduced_costs = None
        row_duals = None
        if has_primal:
            solution = self._highs.getSolution()
            values = np.asarray(solution.col_value, dtype=np.float64)
            if not is_mip and bool(solution.dual_valid):
                reduced_costs = np.asarray(solution.col_dual, dtype=np.float64)
                row_duals = np.asarray(solution.row_dual, dtype=np.float64)
        stats = {
            "simplex_iterations": int(info.simplex_iteration_count),
            "mip_nodes": int(info.mip_node_count) if is_mip else 0,
            "highs_status": self._highs.modelStatusToString(model_status),
        }
        return self._outcome(status, values, seconds, is_mip=is_mip,
                             mip_dual_bound=info.mip_dual_bound, cutoff=cutoff,
                             reduced_costs=reduced_costs, row_duals=row_duals, stats=stats)

    @staticmethod
    def _check(status: Any, operation: str) -> None:
        if int(status) == -1:  # kError; kWarning (1) is tolerated
            raise RuntimeError(f"HiGHS {operation} failed")
