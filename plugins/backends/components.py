"""Backend components as a stack selects them (``[backend] name = "highs"``).

A MILP backend component is an object of the
:class:`~maneuver.plugins.backends.milp.MilpBackend` interface: its name, its
capabilities and ``new_model()``.  Solvers that build models (the flow model, the
closure MILP) hold it and never name a library; these factories are what the
``highs`` and ``cvxpy`` :class:`~maneuver.specs.BackendSpec` entries build.
"""

from __future__ import annotations

from maneuver.plugins.backends.cvxpy_backend import CvxpyBackend, CvxpyOptions
from maneuver.plugins.backends.highs import HighsBackend, HighsOptions

__all__ = ["CvxpyBackend", "CvxpyOptions", "HighsBackend", "HighsOptions", "cvxpy_backend",
           "highs_backend"]


def highs_backend(options: HighsOptions) -> HighsBackend:
    """Factory of the ``highs`` backend component."""
    return HighsBackend(options)


def cvxpy_backend(options: CvxpyOptions) -> CvxpyBackend:
    """Factory of the ``cvxpy`` backend component (cvxpy is imported at the first solve)."""
    return CvxpyBackend(options)
