"""Incumbent heuristics of the itinerary stacks: ``[[heuristics]] name = ...``.

A heuristic is prepared once per mission (``prepare(prepared_mission)``) and then
asked for an order within a deadline (``propose(deadline)``); the interfaces are
:class:`maneuver.protocols.Heuristic` and :class:`maneuver.protocols.PreparedHeuristic`.
Its order's cost is the initial upper bound of the exact searches (thesis §3.3.4:
the GCN's role; here nearest neighbour + 2-opt, Appendix B Algorithm 8).
"""

from __future__ import annotations

from dataclasses import dataclass

from maneuver.budget import Budget, Deadline
from maneuver.problems.itinerary.paths.prepared import PreparedMission
from maneuver.problems.itinerary.paths.terminals import OrderSolution
from maneuver.problems.itinerary.solvers.heuristics import nearest_neighbour_two_opt

__all__ = ["LocalSearchOptions", "NearestNeighbourTwoOpt", "share_of"]


@dataclass(frozen=True)
class LocalSearchOptions:
    """``time_share``: at most this fraction of the remaining budget goes to the heuristic."""

    time_share: float = 0.25

    def __post_init__(self) -> None:
        if not 0 < self.time_share <= 1:
            raise ValueError(f"time_share must be in (0, 1], got {self.time_share}")


def share_of(deadline: Deadline, time_share: float) -> Deadline:
    """A deadline for a heuristic: ``time_share`` of what is left (no limit without one)."""
    remaining = deadline.remaining()
    if remaining == float("inf"):
        return Budget().start()
    return Budget(time_limit=max(1e-3, remaining * time_share)).start()


class NearestNeighbourTwoOpt:
    """Nearest-neighbour order improved by 2-opt and or-opt moves (Appendix Algorithm 8)."""

    name = "nearest_neighbour_two_opt"

    def __init__(self, options: LocalSearchOptions | None = None) -> None:
        self.options = options or LocalSearchOptions()

    def prepare(self, prepared: PreparedMission) -> _PreparedLocalSearch:
        """Bind the heuristic to one mission's terminal matrix."""
        return _PreparedLocalSearch(prepared, self.options.time_share)


class _PreparedLocalSearch:
    def __init__(self, prepared: PreparedMission, time_share: float) -> None:
        self.prepared = prepared
        self.time_share = time_share

    def propose(self, deadline: Deadline) -> OrderSolution | None:
        """An order of the terminals: past the deadline the nearest-neighbour order
        unimproved (computed in milliseconds), so a solve out of time still answers."""
        return nearest_neighbour_two_opt(self.prepared.costs,
                                         share_of(deadline, self.time_share))
