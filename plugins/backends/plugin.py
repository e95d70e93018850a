"""Built-in backends, registered through the public hooks like any third party.

Factories and option classes are :func:`~maneuver.specs.lazy` references: listing
the backends (``maneuver plugins``, ``--help``) imports neither highspy nor cvxpy.
"""

from __future__ import annotations

from collections.abc import Iterable

from maneuver.hookspecs import hookimpl
from maneuver.specs import BackendSpec, CapabilitySpec, lazy

MILP = "milp"
"""Capability: build, solve under a deadline, read values, add rows and re-solve."""

LP_DUALS = "lp_duals"
"""Capability: reduced costs and row duals from an optimal LP-relaxation solve."""

#: What both MILP backends offer (their classes read it from here).
MILP_CAPABILITIES = (MILP, LP_DUALS)
#: What each backend imports, and the extra that installs it (the backend modules
#: read them from here, so that listing the backends imports no solver).
HIGHS_MODULES: tuple[str, ...] = ("highspy",)
CVXPY_MODULES: tuple[str, ...] = ("cvxpy",)
CVXPY_EXTRA = "cvxpy"


@hookimpl
def maneuver_register_capabilities() -> Iterable[CapabilitySpec]:
    """The two MILP capabilities, both implemented by ``MilpBackend`` objects."""
    interface = lazy("maneuver.plugins.backends.milp:MilpBackend")
    return [CapabilitySpec(name=MILP, factory=interface,
                           summary="MILP models: build, solve under a deadline, re-solve"),
            CapabilitySpec(name=LP_DUALS, factory=interface,
                           summary="reduced costs and row duals of the LP relaxation")]


@hookimpl
def maneuver_register_backends() -> Iterable[BackendSpec]:
    """HiGHS (core dependency) and cvxpy (extra ``cvxpy``), both MILP backends."""
    return [
        BackendSpec(name="highs",
                    factory=lazy("maneuver.plugins.backends.components:highs_backend"),
                    config=lazy("maneuver.plugins.backends.highs:HighsOptions"),
                    requires=HIGHS_MODULES, capabilities=MILP_CAPABILITIES,
                    summary="HiGHS MILP solver through highspy"),
        BackendSpec(name="cvxpy",
                    factory=lazy("maneuver.plugins.backends.components:cvxpy_backend"),
                    config=lazy("maneuver.plugins.backends.cvxpy_backend:CvxpyOptions"),
                    requires=CVXPY_MODULES, extra=CVXPY_EXTRA,
                    capabilities=MILP_CAPABILITIES,
                    summary="cvxpy modeling layer (solved by HiGHS through cvxpy)"),
    ]
