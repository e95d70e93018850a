"""The MILP backend interface: what a ``[backend]`` with capability ``"milp"`` offers.

Why an interface: the solvers that build MILPs (the itinerary flow model of thesis
§3.2.1.2 and the closure MILP of §3.3.4) must run on whatever backend a stack names,
HiGHS, cvxpy or a third party's, without knowing which.  A backend component is a
:class:`MilpBackend`: a name, the capabilities it offers and a factory of empty
:class:`MilpModel` objects.  A model is a minimisation MILP built in bulk from numpy
arrays (columns and rows are plain indices), solved under a
:class:`~maneuver.budget.Deadline` and grown between solves (cutting-plane loops).
The interface knows nothing of graphs or of any problem.

Capabilities are plain strings a :class:`~maneuver.specs.BackendSpec` declares and a
solver asks for (``SolverSpec.backend_capabilities``); the stack refuses, when it is
built, a backend lacking one:

* :data:`MILP` (``"milp"``): build, solve under a deadline (a MIP, or its LP
  relaxation with ``relax=True``), read values, add rows and re-solve;
* :data:`LP_DUALS` (``"lp_duals"``): an optimal LP-relaxation solve also returns
  ``reduced_costs`` and ``row_duals`` in the sign convention below (the closure
  MILP's reduced-cost fixing needs them).

Sign convention of the duals (HiGHS'): for ``min c x`` s.t. ``lower <= A x <= upper``,
``row_duals`` ``y`` make ``reduced_costs = c - A^T y``; at an optimum ``y_i >= 0``
where row ``i`` is held at its lower side and ``y_i <= 0`` at its upper side, and a
column at its lower bound has a reduced cost ``>= 0``.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from maneuver.budget import Deadline
from maneuver.plugins.backends.plugin import LP_DUALS, MILP

__all__ = [
    "LP_DUALS",
    "MILP",
    "ArrayMilpModel",
    "MilpBackend",
    "MilpModel",
    "MilpSolution",
    "MilpStatus",
    "RowsFromLists",
    "as_float_array",
    "csr_row_arrays",
    "list_rows_to_csr",
    "proven_bound",
    "respect_cutoff",
]

INF = math.inf

ArrayLike = Sequence[float] | np.ndarray | float
IndexLike = Sequence[int] | np.ndarray


class MilpStatus(enum.Enum):
    """What a solve established (the same coarse view on every backend)."""

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    UNBOUNDED = "unbounded"
    INFEASIBLE_OR_UNBOUNDED = "infeasible_or_unbounded"
    TIME_LIMIT = "time_limit"
    """Stopped by the deadline; ``values`` holds the incumbent when there is one."""
    OBJECTIVE_BOUND = "objective_bound"
    """No solution better than the ``cutoff`` given to :meth:`MilpModel.solve`."""
    OTHER_LIMIT = "other_limit"
    ERROR = "error"


@dataclass
class MilpSolution:
    """The outcome of one :meth:`MilpModel.solve`.

    ``objective`` is the value of ``values`` (``nan`` without a primal solution);
    ``bound`` is a proven lower bound on the optimum of the model as solved: the
    MIP dual bound for a MIP, the LP optimum for a relaxation solved to optimality
    (``-inf`` when nothing is proven, ``inf`` when infeasible).  ``reduced_costs``
    and ``row_duals`` are set for optimal LP solves on backends with
    :data:`LP_DUALS`, in the convention of the module docstring.
    """

    status: MilpStatus
    objective: float
    bound: float
    values: np.ndarray | None
    seconds: float
    reduced_costs: np.ndarray | None = None
    row_duals: np.ndarray | None = None
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def has_solution(self) -> bool:
        """True when ``values`` holds a primal point."""
        return self.values is not None


def respect_cutoff(solution: MilpSolution, cutoff: float | None) -> MilpSolution:
    """``solution`` as the cutoff contract says: no point that is not better than it.

    Why: HiGHS applies ``objective_bound`` in its branch and bound only, so a model its
    presolve solves outright (or a time-out's incumbent) can come back with a point no
    better than the cutoff.  An optimal one proves that nothing beats the cutoff
    (``OBJECTIVE_BOUND``); a time-out's is dropped and the time-out kept.
    """
    if cutoff is None or not solution.has_solution or not solution.objective >= cutoff:
        return solution
    if solution.status is MilpStatus.OPTIMAL:
        return MilpSolution(MilpStatus.OBJECTIVE_BOUND, math.nan, INF, None,
                            solution.seconds, stats=solution.stats)
    return MilpSolution(solution.status, math.nan, solution.bound, None, solution.seconds,
                        stats=solution.stats)


@runtime_checkable
class MilpModel(Protocol):
    """A minimisation MILP ``min c x`` s.t. ``row_lower <= A x <= row_upper``, column
    bounds and integrality, addressed by integer indices.

    The model is kept across solves: rows and bounds may change between them, and
    the same model may be solved as an LP (``relax=True``) and then as a MIP.
    """

    @property
    def num_variables(self) -> int:
        """Number of columns."""
        ...

    @property
    def num_rows(self) -> int:
        """Number of rows."""
        ...

    def add_variables(self, count: int, *, cost: ArrayLike = 0.0, lower: ArrayLike = 0.0,
                      upper: ArrayLike = INF,
                      integer: Sequence[bool] | np.ndarray | bool = False) -> np.ndarray:
        """Add ``count`` columns (scalars broadcast); return their indices (``int64``)."""
        ...

    def add_rows(self, lower: ArrayLike, upper: ArrayLike, starts: IndexLike,
                 indices: IndexLike, values: ArrayLike) -> np.ndarray:
        """Add rows ``lower <= A x <= upper`` in CSR form; return their indices.

        ``starts`` has one entry per row (the offset of its first entry in
        ``indices``/``values``); a trailing total is accepted too.
        """
        ...

    def add_rows_from_lists(self, rows: Sequence[tuple[IndexLike, ArrayLike]],
                            lower: ArrayLike, upper: ArrayLike) -> np.ndarray:
        """Add rows given as ``(indices, values)`` pairs; return their indices."""
        ...

    def set_bounds(self, columns: IndexLike, lower: ArrayLike, upper: ArrayLike) -> None:
        """Change the bounds of ``columns`` (e.g. to fix variables)."""
        ...

    def solve(self, deadline: Deadline | None = None, relax: bool = False, *,
              gap: float = 0.0, cutoff: float | None = None) -> MilpSolution:
        """Solve under ``deadline`` (``relax``: ignore integrality, an LP).

        ``gap`` is the relative MIP gap at which to stop (``0`` proves optimality);
        ``cutoff``: solutions not better than it may be pruned, and
        :attr:`MilpStatus.OBJECTIVE_BOUND` (or ``INFEASIBLE``) says none exists.  An
        expired deadline gives :attr:`MilpStatus.TIME_LIMIT` without solving; a
        solve never raises for a time-out or an infeasible model.
        """
        ...


@runtime_checkable
class MilpBackend(Protocol):
    """What the factory of a ``[backend]`` with capability ``"milp"`` returns."""

    @property
    def name(self) -> str:
        """The registry name (results report it)."""
        ...

    @property
    def capabilities(self) -> tuple[str, ...]:
        """Capabilities offered (:data:`MILP`, :data:`LP_DUALS`, ...)."""
        ...

    def new_model(self) -> MilpModel:
        """An empty model with this backend's options."""
        ...


# -- helpers for implementations: argument normalisation shared by the backends -----


class RowsFromLists:
    """``add_rows_from_lists`` over the model's own ``add_rows`` (a base for backends)."""

    def add_rows(self, lower: ArrayLike, upper: ArrayLike, starts: IndexLike,
                 indices: IndexLike, values: ArrayLike) -> np.ndarray:
        raise NotImplementedError

    def add_rows_from_lists(self, rows: Sequence[tuple[IndexLike, ArrayLike]],
                            lower: ArrayLike, upper: ArrayLike) -> np.ndarray:
        """Add rows given as ``(indices, values)`` pairs (a convenience over CSR)."""
        if not rows:
            return np.zeros(0, dtype=np.int64)
        starts, indices, values = list_rows_to_csr(rows)
        return self.add_rows(lower, upper, starts, indices, values)


class ArrayMilpModel(RowsFromLists):
    """What every backend's model does the same way before its solver sees the data.

    Why a base: ``add_variables``, ``add_rows`` and ``set_bounds`` must accept the same
    scalars, sequences and CSR layouts on every backend (the conformance tests run them
    all over each), so the broadcasts and checks are written here once and a backend
    writes three primitives over arrays already checked: :meth:`_append_columns`,
    :meth:`_append_rows` and :meth:`_change_bounds`.  The base keeps the columns' costs
    (the objective of a returned point is priced from them) and integrality, and the
    row count.
    """

    def __init__(self) -> None:
        self._costs = np.zeros(0)
        self._integer = np.zeros(0, dtype=bool)
        self._num_rows = 0

    @property
    def num_variables(self) -> int:
        """Number of columns."""
        return int(self._costs.size)

    @property
    def num_rows(self) -> int:
        """Number of rows."""
        return self._num_rows

    def add_variables(self, count: int, *, cost: ArrayLike = 0.0, lower: ArrayLike = 0.0,
                      upper: ArrayLike = INF,
                      integer: Sequence[bool] | np.ndarray | bool = False) -> np.ndarray:
        """Add ``count`` columns; return their indices (``int64``)."""
        first = self.num_variables
        if count <= 0:
            return np.zeros(0, dtype=np.int64)
        costs = as_float_array(cost, count)
        lowers, uppers = as_float_array(lower, count), as_float_array(upper, count)
        flags = np.broadcast_to(np.asarray(integer, dtype=bool), (count,))
        self._append_columns(costs, lowers, uppers)
        self._integer = np.concatenate([self._integer, flags])
        self._costs = np.concatenate([self._costs, costs])
        return np.arange(first, first + count, dtype=np.int64)

    def add_rows(self, lower: ArrayLike, upper: ArrayLike, starts: IndexLike,
                 indices: IndexLike, values: ArrayLike) -> np.ndarray:
        """Add rows ``lower <= A x <= upper`` in CSR form (:func:`csr_row_arrays`:
        ``starts`` with or without a trailing total); return their indices."""
        count, starts_array, indices_array, values_array = csr_row_arrays(
            starts, indices, values)
        if count == 0:
            return np.zeros(0, dtype=np.int64)
        first = self._num_rows
        self._append_rows(as_float_array(lower, count), as_float_array(upper, count),
                          starts_array, indices_array, values_array)
        self._num_rows += count
        return np.arange(first, first + count, dtype=np.int64)

    def set_bounds(self, columns: IndexLike, lower: ArrayLike, upper: ArrayLike) -> None:
        """Change the bounds of ``columns`` (e.g. to fix variables)."""
        columns_array = np.ascontiguousarray(columns, dtype=np.int32)
        size = columns_array.size
        if size == 0:
            return
        self._change_bounds(columns_array, as_float_array(lower, size),
                            as_float_array(upper, size))

    def _outcome(self, status: MilpStatus, values: np.ndarray | None, seconds: float, *,
                 is_mip: bool, mip_dual_bound: float, cutoff: float | None,
                 reduced_costs: np.ndarray | None = None,
                 row_duals: np.ndarray | None = None,
                 stats: dict[str, Any] | None = None) -> MilpSolution:
        """The :class:`MilpSolution` the interface promises from what a solver returned.

        The objective is priced here from the kept costs (a solver's own figure can
        disagree with the point it returns: seen with HiGHS 1.16 and a user-supplied
        start), the bound follows :func:`proven_bound` and the cutoff contract
        :func:`respect_cutoff`.
        """
        objective = math.nan if values is None else float(self._costs @ values)
        bound = proven_bound(status, is_mip, mip_dual_bound, objective)
        solution = MilpSolution(status, objective, bound, values, seconds, reduced_costs,
                                row_duals, {} if stats is None else stats)
        return respect_cutoff(solution, cutoff)

    def _append_columns(self, costs: np.ndarray, lowers: np.ndarray,
                        uppers: np.ndarray) -> None:
        """Hand the solver new columns (float64 arrays of one length)."""
        raise NotImplementedError

    def _append_rows(self, lowers: np.ndarray, uppers: np.ndarray, starts: np.ndarray,
                     indices: np.ndarray, values: np.ndarray) -> None:
        """Hand the solver new rows (as :func:`csr_row_arrays` returns them)."""
        raise NotImplementedError

    def _change_bounds(self, columns: np.ndarray, lowers: np.ndarray,
                       uppers: np.ndarray) -> None:
        """Change the bounds of ``columns`` (int32) to ``lowers``/``uppers`` (float64)."""
        raise NotImplementedError


def proven_bound(status: MilpStatus, is_mip: bool, mip_dual_bound: float,
                 objective: float) -> float:
    """The ``bound`` of a :class:`MilpSolution` from what the solver reported.

    Why here: the rule is the interface's, not a backend's.  A MIP proves its dual
    bound when finite (not after an error); an LP its optimum, when optimal; nothing
    otherwise (``-inf``); an infeasible model or one with nothing better than the
    cutoff proves ``inf``.
    """
    if is_mip:
        bound = float(mip_dual_bound)
        if not math.isfinite(bound) or status == MilpStatus.ERROR:
            bound = -INF
    else:
        bound = objective if status == MilpStatus.OPTIMAL else -INF
    if status in (MilpStatus.INFEASIBLE, MilpStatus.OBJECTIVE_BOUND):
        bound = INF
    return bound


def as_float_array(values: ArrayLike, size: int) -> np.ndarray:
    """``values`` as a contiguous float64 array of ``size`` (a scalar broadcasts)."""
    array = np.asarray(values, dtype=np.float64)
    if array.ndim == 0:
        array = np.full(size, float(array))
    if array.shape != (size,):
        raise ValueError(f"expected {size} values, got shape {array.shape}")
    return np.ascontiguousarray(array)


def csr_row_arrays(starts: IndexLike, indices: IndexLike,
                   values: ArrayLike) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """``(count, starts, indices, values)`` of CSR rows, ``starts`` without a trailing
    total (int32, int32, float64, contiguous: what HiGHS takes without a copy)."""
    starts_array = np.ascontiguousarray(starts, dtype=np.int32)
    indices_array = np.ascontiguousarray(indices, dtype=np.int32)
    values_array = np.ascontiguousarray(values, dtype=np.float64)
    if starts_array.size and starts_array[-1] == indices_array.size and (
        starts_array.size > 1 or indices_array.size == 0
    ):
        starts_array = starts_array[:-1]
    if indices_array.size != values_array.size:
        raise ValueError("indices and values must have the same length")
    return int(starts_array.size), starts_array, indices_array, values_array


def list_rows_to_csr(
    rows: Sequence[tuple[IndexLike, ArrayLike]],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(starts, indices, values)`` of rows given as ``(indices, values)`` pairs (a
    scalar value broadcasts over its row's indices)."""
    lengths = np.fromiter((len(index) for index, _ in rows), dtype=np.int64, count=len(rows))
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    indices = np.concatenate([np.asarray(index, dtype=np.int64) for index, _ in rows])
    values = np.concatenate(
        [np.broadcast_to(np.asarray(value, dtype=float), (len(index),))
         for index, value in rows]
    )
    return starts, indices, values
