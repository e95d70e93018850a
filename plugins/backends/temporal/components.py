"""Temporal backend components: the objects a stack's ``[backend]`` builds.

Each factory returns a :class:`TemporalBackend`: a name and ``solve(dtn, deadline)
-> DTNSolution``, the call the R-TDC search makes at its DTN leaves (thesis
§6.2.2.1).  Kept apart from the plugin module so that registering the backends
imports none of the solvers.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from maneuver.budget import Deadline
from maneuver.plugins.backends.temporal import sat
from maneuver.plugins.backends.temporal.dispatch import solve_dtn, solve_stn_network
from maneuver.plugins.backends.temporal.milp import solve_dtn_milp
from maneuver.plugins.backends.temporal.model import DTN, DTNSolution


@dataclass(frozen=True)
class StnOptions:
    """Options of the exact STN backend (none: Bellman-Ford on integers is exact)."""


@dataclass(frozen=True)
class DtnMilpOptions:
    """Options of the big-M MILP backend (none yet: HiGHS' threads are process-wide)."""


@dataclass(frozen=True)
class DtnSatOptions:
    """Options of the lazy SAT backend: which python-sat solver runs the search."""

    solver: str = "glucose4"

    def __post_init__(self) -> None:
        if self.solver not in sat.SOLVERS:
            raise ValueError(
                f"unknown SAT solver {self.solver!r}; known: {', '.join(sat.SOLVERS)}")


@dataclass(frozen=True)
class DtnAutoOptions:
    """Options of the automatic choice (none: see :mod:`.dispatch`)."""


@dataclass(frozen=True)
class TemporalBackend:
    """A chosen temporal backend: ``solve(dtn, deadline)`` returns a verified
    :class:`DTNSolution` (``feasible is None`` once the deadline has passed)."""

    name: str
    solver: Callable[[DTN, Deadline | None], DTNSolution]

    def solve(self, dtn: DTN, deadline: Deadline | None = None) -> DTNSolution:
        """Solve ``dtn`` under ``deadline``."""
        return self.solver(dtn, deadline)


def stn_backend(options: StnOptions) -> TemporalBackend:
    """Factory of ``stn`` (raises ``ValueError`` on real disjunctions when solving)."""
    return TemporalBackend("stn", solve_stn_network)


def dtn_milp_backend(options: DtnMilpOptions) -> TemporalBackend:
    """Factory of ``dtn_milp``."""
    return TemporalBackend("dtn_milp", solve_dtn_milp)


def dtn_sat_backend(options: DtnSatOptions) -> TemporalBackend:
    """Factory of ``dtn_sat``."""
    sat.require()
    name = options.solver

    def solve(dtn: DTN, deadline: Deadline | None = None) -> DTNSolution:
        return sat.solve_dtn_sat(dtn, deadline, solver=name)

    return TemporalBackend("dtn_sat", solve)


def dtn_auto_backend(options: DtnAutoOptions) -> TemporalBackend:
    """Factory of ``dtn_auto``."""

    def solve(dtn: DTN, deadline: Deadline | None = None) -> DTNSolution:
        return solve_dtn(dtn, deadline, "auto")

    return TemporalBackend("dtn_auto", solve)
