"""Backend components as a stack selects them (``[backend] name = "highs"``).

A backend component carries the backend's name and options; solvers that build
models (the flow model, the closure MILP) read them to choose and tune the
library that solves the model.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class HighsOptions:
    """Options of the HiGHS MILP backend (none yet: HiGHS' thread pool is global to a
    process, so a per-stack thread count could not be honoured)."""


@dataclass(frozen=True)
class CvxpyOptions:
    """Options of the cvxpy modeling layer (none yet: models are solved by HiGHS)."""


@dataclass(frozen=True)
class MilpBackend:
    """A chosen MILP backend: its name and options."""

    name: str
    options: HighsOptions | CvxpyOptions


def highs_backend(options: HighsOptions) -> MilpBackend:
    """Factory of the ``highs`` backend component."""
    return MilpBackend("highs", options)


def cvxpy_backend(options: CvxpyOptions) -> MilpBackend:
    """Factory of the ``cvxpy`` backend component."""
    return MilpBackend("cvxpy", options)
