"""Built-in backends, registered through the public hooks like any third party."""

from __future__ import annotations

from collections.abc import Iterable

from maneuver.hookspecs import hookimpl
from maneuver.plugins.backends.components import (
    CvxpyBackend,
    CvxpyOptions,
    HighsBackend,
    HighsOptions,
    cvxpy_backend,
    highs_backend,
)
from maneuver.specs import BackendSpec


@hookimpl
def maneuver_register_backends() -> Iterable[BackendSpec]:
    """HiGHS (core dependency) and cvxpy (extra ``cvxpy``), both MILP backends."""
    return [
        BackendSpec(name="highs", factory=highs_backend, config=HighsOptions,
                    requires=("highspy",), capabilities=HighsBackend.capabilities,
                    summary="HiGHS MILP solver through highspy"),
        BackendSpec(name="cvxpy", factory=cvxpy_backend, config=CvxpyOptions,
                    requires=("cvxpy",), extra="cvxpy", capabilities=CvxpyBackend.capabilities,
                    summary="cvxpy modeling layer (solved by HiGHS through cvxpy)"),
    ]
