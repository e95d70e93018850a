"""Bounds and heuristics of the itinerary problem, as stack components.

Bounds are admissible estimates of the cost still to pay from a terminal through a
set of remaining terminals to the destination (thesis §3.3.4 Eq. 3.11, §3.3.5 MST);
heuristics propose an initial order whose cost is the initial upper bound of the
exact searches (thesis §3.3.4: the GCN's role; here nearest neighbour + 2-opt).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from maneuver.budget import Budget, Deadline
from maneuver.problems.itinerary.prepared import PreparedMission
from maneuver.problems.itinerary.solvers.bounds import mst_remaining, zeta_remaining
from maneuver.problems.itinerary.solvers.heuristics import nearest_neighbour_two_opt
from maneuver.problems.itinerary.terminals import OrderSolution
from maneuver.specs import NoOptions


class ZetaBound:
    """Eq. 3.11: half the sum of the cheapest links of each remaining terminal."""

    name = "zeta"

    def __init__(self, options: NoOptions | None = None) -> None:
        self.options = options

    def remaining(self, costs: np.ndarray, current: int, remaining: np.ndarray) -> float:
        """Lower bound on the cost from ``current`` through ``remaining`` to the destination."""
        return zeta_remaining(costs, current, remaining)


class MinimumSpanningTreeBound:
    """§3.3.5: MST of the remaining terminals plus the cheapest links in and out."""

    name = "mst"

    def __init__(self, options: NoOptions | None = None) -> None:
        self.options = options

    def remaining(self, costs: np.ndarray, current: int, remaining: np.ndarray) -> float:
        """Lower bound on the cost from ``current`` through ``remaining`` to the destination."""
        return mst_remaining(costs, current, remaining)


@dataclass(frozen=True)
class LocalSearchOptions:
    """``time_share``: at most this fraction of the remaining budget goes to the heuristic."""

    time_share: float = 0.25

    def __post_init__(self) -> None:
        if not 0 < self.time_share <= 1:
            raise ValueError(f"time_share must be in (0, 1], got {self.time_share}")


class NearestNeighbourTwoOpt:
    """Nearest-neighbour order improved by 2-opt and or-opt moves (Appendix Algorithm 8)."""

    name = "nearest_neighbour_two_opt"

    def __init__(self, options: LocalSearchOptions | None = None) -> None:
        self.options = options or LocalSearchOptions()

    def propose(self, prepared: PreparedMission, deadline: Deadline) -> OrderSolution | None:
        """An order of the terminals, or ``None`` when the budget is already spent."""
        if deadline.expired():
            return None
        remaining = deadline.remaining()
        if remaining == float("inf"):
            return nearest_neighbour_two_opt(prepared.costs, Budget().start())
        share = max(1e-3, remaining * self.options.time_share)
        local = Budget(time_limit=share).start()
        return nearest_neighbour_two_opt(prepared.costs, local)
