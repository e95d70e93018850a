"""cvxpy as a modeling layer, solved by HiGHS (architecture: ``plugins/backends``).

cvxpy is an optional extra (``pip install 'maneuver[cvxpy]'``): it is imported
inside the functions, never at module import, so the rest of the package works
without it.  The module is named ``cvxpy_backend`` so that it never shadows the
``cvxpy`` package itself.  Statuses are mapped onto the same
:class:`~maneuver.plugins.backends.highs.MilpStatus` as the native backend, so
callers treat both backends alike (the conformance rule of the architecture).
"""

from __future__ import annotations

import importlib.util
import math
import time
from dataclasses import dataclass
from typing import Any

from maneuver.budget import Deadline
from maneuver.plugins.backends.highs import MilpStatus, mute_banner

REQUIRED_MODULES: tuple[str, ...] = ("cvxpy",)
"""Modules this backend imports (checked with :func:`importlib.util.find_spec`)."""

EXTRA = "cvxpy"
"""The extra that installs :data:`REQUIRED_MODULES`."""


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


@dataclass
class CvxpySolution:
    """Outcome of :func:`solve_with_highs`: status, objective and the cvxpy bound."""

    status: MilpStatus
    objective: float
    bound: float
    seconds: float
    raw_status: str


def _map_status(raw: str | None) -> MilpStatus:
    import cvxpy

    if raw == cvxpy.OPTIMAL:
        return MilpStatus.OPTIMAL
    if raw in (cvxpy.INFEASIBLE, cvxpy.INFEASIBLE_INACCURATE):
        return MilpStatus.INFEASIBLE
    if raw in (cvxpy.UNBOUNDED, cvxpy.UNBOUNDED_INACCURATE):
        return MilpStatus.UNBOUNDED
    if raw in (cvxpy.USER_LIMIT, cvxpy.OPTIMAL_INACCURATE):
        return MilpStatus.TIME_LIMIT
    return MilpStatus.ERROR


def solve_with_highs(
    problem: Any,
    deadline: Deadline | None = None,
    *,
    gap: float = 0.0,
    options: dict[str, Any] | None = None,
) -> CvxpySolution:
    """Solve a cvxpy ``Problem`` (minimisation) with HiGHS under ``deadline``.

    ``gap`` is HiGHS' ``mip_rel_gap`` (0 for proofs).  A time-out or a solver
    error never raises: it comes back as a status.  ``bound`` is the optimum for
    an optimal solve and ``-inf`` otherwise (cvxpy does not expose the MIP dual
    bound of an interrupted solve).
    """
    cvxpy = require()
    settings: dict[str, Any] = {"mip_rel_gap": float(gap), "output_flag": False}
    if deadline is not None and math.isfinite(deadline.remaining()):
        remaining = deadline.remaining()
        if remaining <= 0:
            return CvxpySolution(MilpStatus.TIME_LIMIT, math.nan, -math.inf, 0.0, "not started")
        settings["time_limit"] = float(remaining)
    settings.update(options or {})
    mute_banner()
    started = time.perf_counter()
    try:
        problem.solve(solver=cvxpy.HIGHS, verbose=False, **settings)
    except cvxpy.error.SolverError as error:
        return CvxpySolution(MilpStatus.ERROR, math.nan, -math.inf,
                             time.perf_counter() - started, str(error))
    seconds = time.perf_counter() - started
    status = _map_status(problem.status)
    value = problem.value
    objective = float(value) if value is not None and math.isfinite(float(value)) else math.nan
    if status == MilpStatus.OPTIMAL:
        bound = objective
    elif status == MilpStatus.INFEASIBLE:
        bound = math.inf
    else:
        bound = -math.inf
    return CvxpySolution(status, objective, bound, seconds, str(problem.status))
