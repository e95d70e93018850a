"""The itinerary solvers as stack components: one class per registered solver
(the MILP-based ones are in :mod:`~maneuver.problems.itinerary.components.milp_solvers`).

Each class adapts a pure solver core from :mod:`maneuver.problems.itinerary.solvers`
to the framework: it prepares the mission (cached shortest paths, terminal matrix,
feasibility), runs the core within the budget, and builds the ``Result`` with the
full path, the first-visit order and the counters.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Literal

from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.path_table import OutOfTime
from maneuver.problems.itinerary.prepared import PreparedMission, prepare
from maneuver.problems.itinerary.results import (
    infeasible_result,
    order_result,
    out_of_time_result,
    path_result,
    unknown_result,
)
from maneuver.problems.itinerary.solvers.astar import astar_planning_domain
from maneuver.problems.itinerary.solvers.branch_and_bound import solve_branch_and_bound
from maneuver.problems.itinerary.solvers.held_karp import held_karp
from maneuver.problems.itinerary.terminals import OrderSolution
from maneuver.protocols import SolveContextLike
from maneuver.result import Result
from maneuver.stack import SolverComponents


class ItinerarySolver:
    """Shared path: prepare, answer the trivial cases, search, build the result."""

    def __init__(self, config: Any, components: SolverComponents) -> None:
        self.config = config
        self.components = components

    def solve(self, mission: Mission, context: SolveContextLike) -> Result:
        if not isinstance(mission, Mission):
            raise TypeError(f"itinerary solvers take a Mission, not {type(mission).__name__}")
        try:
            prepared = prepare(mission, context.deadline)
        except OutOfTime as stop:
            return out_of_time_result(stop)
        if prepared.infeasible_reason is not None:
            return infeasible_result(prepared)
        if prepared.k == 0:
            trivial = OrderSolution((), float(prepared.costs[0, -1]), True,
                                    float(prepared.costs[0, -1]), {})
            return order_result(prepared, trivial)
        return self.search(prepared, context)

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        raise NotImplementedError

    def initial_incumbent(self, prepared: PreparedMission,
                          context: SolveContextLike) -> tuple[OrderSolution | None, float]:
        """Best order the stack's heuristics propose, and the seconds they took."""
        started = time.perf_counter()
        best: OrderSolution | None = None
        for heuristic in self.components.heuristics:
            proposal = heuristic.prepare(prepared).propose(context.deadline)
            if proposal is not None and (best is None or proposal.cost < best.cost):
                best = proposal
                context.report_incumbent(proposal.cost, heuristic.name)
        return best, time.perf_counter() - started

    def finish(self, prepared: PreparedMission, solution: OrderSolution,
               stats: dict[str, Any]) -> Result:
        """Order result, or ``unknown`` when the budget ran out before any order."""
        if len(solution.order) != prepared.k:
            return unknown_result(prepared, {**solution.stats, **stats},
                                  "the budget ran out before any solution was found")
        return order_result(prepared, solution, stats)


def timed(function: Any, *args: Any, **kwargs: Any) -> tuple[Any, float]:
    started = time.perf_counter()
    value = function(*args, **kwargs)
    return value, time.perf_counter() - started


@dataclass(frozen=True)
class DynamicProgrammingOptions:
    """``max_states``: refuse (and fall back to a heuristic order) above this many DP states."""

    max_states: int | None = None

    def __post_init__(self) -> None:
        value = self.max_states
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                  or value < 1):
            raise ValueError(f"max_states must be a positive integer (or unset), "
                             f"got {value!r}")


class DynamicProgrammingSolver(ItinerarySolver):
    """Held-Karp over subsets of mandatory nodes (thesis §3.3.5 DP baseline)."""

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        solution, seconds = timed(held_karp, prepared.costs, context.deadline,
                                   max_states=self.config.max_states)
        return self.finish(prepared, solution, {"search_seconds": seconds})


@dataclass(frozen=True)
class BranchAndBoundOptions:
    """``dominance``: also prune a tree node reached more expensively before with the same
    last node and visited set (exact; off by default to match the thesis' B&B)."""

    dominance: bool = False


class BranchAndBoundSolver(ItinerarySolver):
    """Depth-first B&B over the mandatory search tree (thesis §3.3.4)."""

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        incumbent, heuristic_seconds = self.initial_incumbent(prepared, context)
        component = self.components.bound
        started = time.perf_counter()
        node_bound = component.prepare(prepared) if component is not None else None
        bound_seconds = time.perf_counter() - started
        solution, seconds = timed(
            solve_branch_and_bound, prepared.costs, context.deadline, incumbent=incumbent,
            bound=node_bound, dominance=self.config.dominance)
        return self.finish(prepared, solution, {
            "search_seconds": seconds, "heuristic_seconds": heuristic_seconds,
            "bound_prepare_seconds": bound_seconds,
            "bound_name": component.name if component is not None else "none",
            "initial_upper_bound": incumbent.cost if incumbent else None})


@dataclass(frozen=True)
class AStarOptions:
    """``heuristic``: ``mst`` (thesis §3.3.5) or ``zero`` (Dijkstra on the planning domain)."""

    heuristic: Literal["mst", "zero"] = "mst"


class AStarSolver(ItinerarySolver):
    """Forward A* over the planning domain of thesis Table 3.4."""

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        graph = prepared.mission.graph
        mission = prepared.mission
        started = time.perf_counter()
        try:  # every node's cost to the terminals: O(n·k), no n x n matrix
            to_targets = (prepared.paths.distances_to(prepared.terminals[1:], context.deadline)
                          if self.config.heuristic == "mst" else None)
        except OutOfTime as stop:
            return unknown_result(prepared, {"search_seconds": time.perf_counter() - started},
                                  str(stop))
        outcome = astar_planning_domain(
            graph.out_indptr, graph.out_indices, graph.out_weights, None,
            mission.start_index, mission.dest_index, mission.required_indices,
            context.deadline, heuristic=self.config.heuristic, to_targets=to_targets,
            closure=prepared.costs)
        stats = {**outcome.stats, "search_seconds": time.perf_counter() - started}
        if outcome.path is None:
            return unknown_result(prepared, stats,
                                  "the budget ran out before any solution was found")
        return path_result(prepared, outcome.path, proven=outcome.proven_optimal,
                           bound=outcome.bound, stats=stats, solver_cost=outcome.cost)
