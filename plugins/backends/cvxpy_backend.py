"""cvxpy as a MILP backend, solved by HiGHS (architecture: ``plugins/backends``).

Why a second backend: it proves the MILP interface
(:mod:`maneuver.plugins.backends.milp`) is not HiGHS' API in disguise, and it is
the modeling layer a user of cvxpy already trusts.  :class:`CvxpyModel` accumulates
the same arrays as :class:`~maneuver.plugins.backends.highs.HighsModel` (costs,
bounds, integrality, CSR rows) and builds a fresh cvxpy ``Problem`` from them on
each :meth:`~CvxpyModel.solve`, so rows added between solves (cutting-plane loops)
simply take part in the next one.  There is no warm start: every solve compiles
and solves from scratch, which is slower than the native backend but exact.

Capabilities: ``milp`` and ``lp_duals``.  On an LP solve cvxpy returns the dual
value of each constraint (through HiGHS); they are mapped onto the interface's
convention: a row dual ``y_i`` is ``-λ`` of an equality, ``-μ`` of an upper side,
``+ν`` of a lower side (cvxpy's multipliers of ``==``, ``<=`` and ``>=``), and the
reduced costs are ``c - A^T y`` (column bounds are cvxpy variable bounds, whose
multipliers are exactly those reduced costs).  The tests check both against HiGHS.

Ctrl-C stops a solve: cvxpy creates and runs its own ``highspy.Highs``, out of
reach, so in the main thread the whole ``Problem.solve`` runs on the solver thread
of :mod:`~maneuver.plugins.backends.interrupts` with
:func:`~maneuver.plugins.backends.interrupts.capturing_highs` active, which attaches
a stop flag to the ``Highs`` cvxpy creates there; on ``KeyboardInterrupt`` the flag
is raised, HiGHS returns within milliseconds and the interrupt is re-raised.

cvxpy is an optional extra (``pip install 'maneuver[cvxpy]'``): it is imported
inside the functions, never at module import, so the rest of the package works
without it.  The module is named ``cvxpy_backend`` so that it never shadows the
``cvxpy`` package itself.
"""

from __future__ import annotations

import importlib.util
import math
import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.sparse import csr_matrix

from maneuver.budget import Deadline
from maneuver.plugins.backends.interrupts import (
    SolveInterrupt,
    capturing_highs,
    interruptible_here,
    run_interruptibly,
)
from maneuver.plugins.backends.milp import ArrayMilpModel, MilpSolution, MilpStatus
from maneuver.plugins.backends.plugin import CVXPY_EXTRA, CVXPY_MODULES, LP_DUALS, MILP
from maneuver.plugins.backends.quiet import native_output_silenced

__all__ = ["CvxpyBackend", "CvxpyModel", "CvxpyOptions", "available", "require"]

REQUIRED_MODULES: tuple[str, ...] = CVXPY_MODULES
"""Modules this backend imports (checked with :func:`importlib.util.find_spec`)."""

EXTRA = CVXPY_EXTRA
"""The extra that installs :data:`REQUIRED_MODULES`."""

INF = math.inf
_PRIMAL_FEASIBLE = 2
"""HiGHS' ``kSolutionStatusFeasible`` in ``HighsInfo.primal_solution_status``."""

_STATUSES: dict[str, MilpStatus] = {
    "optimal": MilpStatus.OPTIMAL,
    "optimal_inaccurate": MilpStatus.OPTIMAL,
    "infeasible": MilpStatus.INFEASIBLE,
    "infeasible_inaccurate": MilpStatus.INFEASIBLE,
    "unbounded": MilpStatus.UNBOUNDED,
    "unbounded_inaccurate": MilpStatus.UNBOUNDED,
    "infeasible_or_unbounded": MilpStatus.INFEASIBLE_OR_UNBOUNDED,
    "user_limit": MilpStatus.TIME_LIMIT,
}
"""cvxpy's status strings (``cvxpy.settings``); any other one is an error."""


def available() -> bool:
    """Whether cvxpy is importable and has the HIGHS solver."""
    if importlib.util.find_spec("cvxpy") is None:
        return False
    import cvxpy

    return "HIGHS" in cvxpy.installed_solvers()


def require() -> Any:
    """Import and return cvxpy, or raise ``ImportError`` with the install hint."""
    if importlib.util.find_spec("cvxpy") is None:
        raise ImportError("the cvxpy backend needs cvxpy: pip install 'maneuver[cvxpy]'")
    import cvxpy

    if "HIGHS" not in cvxpy.installed_solvers():
        raise ImportError("cvxpy is installed without the HIGHS solver: pip install highspy")
    return cvxpy


@dataclass(frozen=True)
class CvxpyOptions:
    """Options of the cvxpy backend (none yet: models are solved by HiGHS, the one
    solver whose duals are mapped and checked)."""


def _solve_problem(cp: Any, problem: Any, settings: dict[str, Any]) -> None:
    """``problem.solve`` with HiGHS, stopped by Ctrl-C when called from the main thread.

    There it runs on the solver thread with every ``Highs`` cvxpy creates attached
    to a :class:`~maneuver.plugins.backends.interrupts.SolveInterrupt`; elsewhere no
    signal can reach the caller and it runs here, untouched.  Either way HiGHS' own
    logging is off (``settings``) and the output descriptors are silenced for the
    call (:func:`~maneuver.plugins.backends.quiet.native_output_silenced`): whatever
    a version prints never reaches stdout or stderr.
    """
    with native_output_silenced():
        _solve_problem_here(cp, problem, settings)


def _solve_problem_here(cp: Any, problem: Any, settings: dict[str, Any]) -> None:
    def solve() -> None:
        problem.solve(solver=cp.HIGHS, verbose=False, **settings)

    if not interruptible_here():
        solve()
        return
    interrupt = SolveInterrupt()

    def work() -> None:
        with capturing_highs(interrupt):
            solve()

    run_interruptibly(work, interrupt)


class CvxpyBackend:
    """The ``cvxpy`` backend component: a factory of :class:`CvxpyModel` objects."""

    name = "cvxpy"
    capabilities: tuple[str, ...] = (MILP, LP_DUALS)

    def __init__(self, options: CvxpyOptions | None = None) -> None:
        self.options = options or CvxpyOptions()
        # cvxpy takes most of a second to import: here, when the stack is assembled,
        # not inside the first solve, whose time limit it would eat
        if importlib.util.find_spec("cvxpy") is not None:
            require()

    def new_model(self) -> CvxpyModel:
        """An empty model (cvxpy is imported when the backend is built)."""
        return CvxpyModel()

    def __repr__(self) -> str:
        return f"CvxpyBackend({self.options!r})"


class CvxpyModel(ArrayMilpModel):
    """A minimisation MILP kept as arrays and solved through a cvxpy ``Problem``."""

    def __init__(self) -> None:
        super().__init__()
        self._lower = np.zeros(0)
        self._upper = np.zeros(0)
        self._row_lower: list[np.ndarray] = []
        self._row_upper: list[np.ndarray] = []
        self._chunks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._matrix: csr_matrix | None = None

    # -- building: the primitives of ArrayMilpModel -------------------------------

    def _append_columns(self, costs: np.ndarray, lowers: np.ndarray,
                        uppers: np.ndarray) -> None:
        self._lower = np.concatenate([self._lower, lowers])
        self._upper = np.concatenate([self._upper, uppers])
        self._matrix = None

    def _append_rows(self, lowers: np.ndarray, uppers: np.ndarray, starts: np.ndarray,
                     indices: np.ndarray, values: np.ndarray) -> None:
        if indices.size and (indices.min() < 0 or indices.max() >= self.num_variables):
            raise ValueError(f"row entries must index columns 0..{self.num_variables - 1}")
        self._row_lower.append(lowers)
        self._row_upper.append(uppers)
        self._chunks.append((starts.copy(), indices.copy(), values.copy()))
        self._matrix = None

    def _change_bounds(self, columns: np.ndarray, lowers: np.ndarray,
                       uppers: np.ndarray) -> None:
        self._lower[columns] = lowers
        self._upper[columns] = uppers

    def _assembled(self) -> csr_matrix:
        """All rows as one CSR matrix (rebuilt only after rows or columns change)."""
        if self._matrix is None:
            pointers, offset = [], 0
            for starts, indices, _ in self._chunks:
                pointers.append(starts.astype(np.int64) + offset)
                offset += indices.size
            indptr = np.concatenate([*pointers, [offset]]).astype(np.int64)
            indices = np.concatenate([np.zeros(0, np.int32)] + [c[1] for c in self._chunks])
            data = np.concatenate([np.zeros(0)] + [c[2] for c in self._chunks])
            self._matrix = csr_matrix((data, indices, indptr),
                                      shape=(self._num_rows, self.num_variables))
        return self._matrix

    # -- solving --------------------------------------------------------------

    def solve(self, deadline: Deadline | None = None, relax: bool = False, *,
              gap: float | None = 0.0, cutoff: float | None = None) -> MilpSolution:
        """Build the cvxpy problem and solve it with HiGHS under ``deadline``.

        Same contract as :meth:`~maneuver.plugins.backends.milp.MilpModel.solve`: a
        time-out or a solver error comes back as a status, never as an exception;
        Ctrl-C in the main thread stops HiGHS and raises ``KeyboardInterrupt``.
        """
        settings: dict[str, Any] = {"output_flag": False, "log_to_console": False}
        started = time.perf_counter()
        if self.num_variables == 0:
            return MilpSolution(MilpStatus.OPTIMAL, 0.0, 0.0, np.zeros(0), 0.0,
                                np.zeros(0), np.zeros(self._num_rows))
        cp = require()
        is_mip = bool(self._integer.any()) and not relax
        problem, parts, sides = self._problem(cp, is_mip)
        if deadline is not None:  # measured after the import and the problem's build
            remaining = deadline.remaining()
            if remaining <= 0:
                return MilpSolution(MilpStatus.TIME_LIMIT, math.nan, -INF, None,
                                    time.perf_counter() - started)
            if math.isfinite(remaining):
                settings["time_limit"] = float(remaining)
        if gap is not None:
            settings["mip_rel_gap"] = float(gap)
        if cutoff is not None:
            settings["objective_bound"] = float(cutoff)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # "solution may be inaccurate" on limits
                _solve_problem(cp, problem, settings)
        except cp.error.SolverError as error:
            return MilpSolution(MilpStatus.ERROR, math.nan, -INF, None,
                                time.perf_counter() - started, stats={"cvxpy_status": str(error)})
        seconds = time.perf_counter() - started
        return self._read_back(cp, problem, parts, sides, is_mip, deadline, cutoff, seconds)

    def _problem(self, cp: Any, is_mip: bool) -> tuple[Any, list, list]:
        """The cvxpy problem: one variable per kind of column, rows split by side."""
        matrix = self._assembled()
        groups = [np.flatnonzero(self._integer), np.flatnonzero(~self._integer)] if is_mip \
            else [np.arange(self.num_variables)]
        parts: list[tuple[np.ndarray, Any]] = []
        objective: Any = 0
        product: Any = 0
        for columns, is_integer in zip(groups, (True, False) if is_mip else (False,),
                                       strict=True):
            if columns.size == 0:
                continue
            variable = cp.Variable(columns.size, integer=is_integer,
                                   bounds=[self._lower[columns], self._upper[columns]])
            parts.append((columns, variable))
            objective = objective + self._costs[columns] @ variable
            if matrix.shape[0]:
                product = product + matrix[:, columns] @ variable
        lower = np.concatenate([np.zeros(0), *self._row_lower])
        upper = np.concatenate([np.zeros(0), *self._row_upper])
        equal = lower == upper
        constraints, sides = [], []
        for rows, sign, make in (
            (np.flatnonzero(equal), -1.0, lambda e, r: e == lower[r]),
            (np.flatnonzero(~equal & np.isfinite(upper)), -1.0, lambda e, r: e <= upper[r]),
            (np.flatnonzero(~equal & np.isfinite(lower)), 1.0, lambda e, r: e >= lower[r]),
        ):
            if rows.size:
                constraint = make(product[rows], rows)
                constraints.append(constraint)
                sides.append((rows, sign, constraint))
        return cp.Problem(cp.Minimize(objective), constraints), parts, sides

    def _read_back(self, cp: Any, problem: Any, parts: list, sides: list, is_mip: bool,
                   deadline: Deadline | None, cutoff: float | None,
                   seconds: float) -> MilpSolution:
        info = problem.solver_stats.extra_stats if problem.solver_stats is not None else None
        raw = problem.status
        has_primal = info is not None and int(info.primal_solution_status) == _PRIMAL_FEASIBLE \
            and all(variable.value is not None for _, variable in parts)
        status = _STATUSES.get(str(raw), MilpStatus.ERROR)
        if status is MilpStatus.TIME_LIMIT:
            # cvxpy folds HiGHS' time and objective-bound stops into one status.
            stopped_by_cutoff = cutoff is not None and not has_primal and (
                deadline is None or not deadline.expired())
            if stopped_by_cutoff:
                status = MilpStatus.OBJECTIVE_BOUND
        values = None
        reduced_costs = row_duals = None
        if has_primal:
            values = np.zeros(self.num_variables)
            for columns, variable in parts:
                values[columns] = np.asarray(variable.value, dtype=np.float64).reshape(-1)
            if not is_mip and status == MilpStatus.OPTIMAL:
                row_duals = np.zeros(self._num_rows)
                for rows, sign, constraint in sides:
                    if constraint.dual_value is None:
                        row_duals = None
                        break
                    row_duals[rows] += sign * np.asarray(constraint.dual_value).reshape(-1)
                if row_duals is not None:
                    reduced_costs = self._costs - self._assembled().T @ row_duals
        stats: dict[str, Any] = {"cvxpy_status": str(raw)}
        if info is not None:
            stats["simplex_iterations"] = int(info.simplex_iteration_count)
            stats["mip_nodes"] = int(info.mip_node_count) if is_mip else 0
        return self._outcome(status, values, seconds, is_mip=is_mip,
                             mip_dual_bound=info.mip_dual_bound if info is not None else -INF,
                             cutoff=cutoff, reduced_costs=reduced_costs, row_duals=row_duals,
                             stats=stats)
