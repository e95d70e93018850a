"""Built-in backends, registered through the public hooks like any third party."""

from __future__ import annotations

from collections.abc import Iterable

from maneuver.hookspecs import hookimpl
from maneuver.plugins.backends.components import (
    CvxpyOptions,
    HighsOptions,
    cvxpy_backend,
    highs_backend,
)
from maneuver.specs import BackendSpec


@hookimpl
def maneuver_register_backends() -> Iterable[BackendSpec]:
    """HiGHS (core dependency) and cvxpy (extra ``cvxpy``)."""
    return [
        BackendSpec(name="highs", factory=highs_backend, config=HighsOptions,
                    requires=("highspy",), capability="milp",
                    summary="HiGHS MILP solver through highspy"),
        BackendSpec(name="cvxpy", factory=cvxpy_backend, config=CvxpyOptions,
                    requires=("cvxpy",), extra="cvxpy", capability="milp",
                    summary="cvxpy modeling layer (solved by HiGHS through cvxpy)"),
    ]
