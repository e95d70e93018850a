"""Built-in backends, registered through the public hooks like any third party.

Factories and option classes are :func:`~maneuver.specs.lazy` references: listing
the backends (``maneuver plugins``, ``--help``) imports neither highspy nor cvxpy.
"""

from __future__ import annotations

from collections.abc import Iterable

from maneuver.hookspecs import hookimpl
from maneuver.specs import BackendSpec, lazy

#: What both MILP backends offer (their classes state the same; a test checks it).
MILP_CAPABILITIES = ("milp", "lp_duals")


@hookimpl
def maneuver_register_backends() -> Iterable[BackendSpec]:
    """HiGHS (core dependency) and cvxpy (extra ``cvxpy``), both MILP backends."""
    return [
        BackendSpec(name="highs",
                    factory=lazy("maneuver.plugins.backends.components:highs_backend"),
                    config=lazy("maneuver.plugins.backends.highs:HighsOptions"),
                    requires=("highspy",), capabilities=MILP_CAPABILITIES,
                    summary="HiGHS MILP solver through highspy"),
        BackendSpec(name="cvxpy",
                    factory=lazy("maneuver.plugins.backends.components:cvxpy_backend"),
                    config=lazy("maneuver.plugins.backends.cvxpy_backend:CvxpyOptions"),
                    requires=("cvxpy",), extra="cvxpy", capabilities=MILP_CAPABILITIES,
                    summary="cvxpy modeling layer (solved by HiGHS through cvxpy)"),
    ]
