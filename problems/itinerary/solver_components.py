"""The itinerary solvers as stack components: one class per registered solver.

Each class adapts a pure solver core from :mod:`maneuver.problems.itinerary.solvers`
to the framework: it prepares the mission (cached shortest paths, terminal matrix,
feasibility), runs the core within the budget, and builds the ``Result`` with the
full path, the first-visit order and the counters.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Literal

from maneuver.problems.itinerary.components import MinimumSpanningTreeBound, ZetaBound
from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.prepared import PreparedMission, prepare
from maneuver.problems.itinerary.results import (
    infeasible_result,
    order_result,
    path_result,
    unknown_result,
)
from maneuver.problems.itinerary.solvers.astar import astar_planning_domain
from maneuver.problems.itinerary.solvers.branch_and_bound import solve_branch_and_bound
from maneuver.problems.itinerary.solvers.closure_milp import solve_closure_milp
from maneuver.problems.itinerary.solvers.flow import solve_flow_model
from maneuver.problems.itinerary.solvers.held_karp import held_karp
from maneuver.problems.itinerary.terminals import OrderSolution
from maneuver.protocols import SolveContextLike
from maneuver.result import Result
from maneuver.stack import SolverComponents


class _ItinerarySolver:
    """Shared path: prepare, answer the trivial cases, search, build the result."""

    def __init__(self, config: Any, components: SolverComponents) -> None:
        self.config = config
        self.components = components

    def solve(self, mission: Mission, context: SolveContextLike) -> Result:
        if not isinstance(mission, Mission):
            raise TypeError(f"itinerary solvers take a Mission, not {type(mission).__name__}")
        prepared = prepare(mission)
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
            proposal = heuristic.propose(prepared, context.deadline)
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


def _timed(function: Any, *args: Any, **kwargs: Any) -> tuple[Any, float]:
    started = time.perf_counter()
    value = function(*args, **kwargs)
    return value, time.perf_counter() - started


@dataclass(frozen=True)
class DynamicProgrammingOptions:
    """``max_states``: refuse (and fall back to a heuristic order) above this many DP states."""

    max_states: int | None = None


class DynamicProgrammingSolver(_ItinerarySolver):
    """Held-Karp over subsets of mandatory nodes (thesis §3.3.5 DP baseline)."""

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        solution, seconds = _timed(held_karp, prepared.costs, context.deadline,
                                   max_states=self.config.max_states)
        return self.finish(prepared, solution, {"search_seconds": seconds})


@dataclass(frozen=True)
class BranchAndBoundOptions:
    """``dominance``: also prune a tree node reached more expensively before with the same
    last node and visited set (exact; off by default to match the thesis' B&B)."""

    dominance: bool = False


class BranchAndBoundSolver(_ItinerarySolver):
    """Depth-first B&B over the mandatory search tree (thesis §3.3.4)."""

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        incumbent, heuristic_seconds = self.initial_incumbent(prepared, context)
        solution, seconds = _timed(
            solve_branch_and_bound, prepared.costs, context.deadline, incumbent=incumbent,
            bound=_engine_bound(self.components.bound), dominance=self.config.dominance)
        return self.finish(prepared, solution, {"search_seconds": seconds,
                                                "heuristic_seconds": heuristic_seconds,
                                                "initial_upper_bound":
                                                    incumbent.cost if incumbent else None})


def _engine_bound(component: Any) -> Any:
    """Built-in bounds by name (their cached per-set vectors), others as components."""
    if component is None:
        return "none"
    if isinstance(component, ZetaBound | MinimumSpanningTreeBound):
        return component.name
    return component


@dataclass(frozen=True)
class AStarOptions:
    """``heuristic``: ``mst`` (thesis §3.3.5) or ``zero`` (Dijkstra on the planning domain)."""

    heuristic: Literal["mst", "zero"] = "mst"


class AStarSolver(_ItinerarySolver):
    """Forward A* over the planning domain of thesis Table 3.4."""

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        graph = prepared.mission.graph
        mission = prepared.mission
        outcome, seconds = _timed(
            astar_planning_domain, graph.out_indptr, graph.out_indices, graph.out_weights,
            prepared.paths.dist, mission.start_index, mission.dest_index,
            mission.required_indices, context.deadline, heuristic=self.config.heuristic)
        stats = {**outcome.stats, "search_seconds": seconds}
        if outcome.path is None:
            return unknown_result(prepared, stats,
                                  "the budget ran out before any solution was found")
        return path_result(prepared, outcome.path, proven=outcome.proven_optimal,
                           bound=outcome.bound, stats=stats, solver_cost=outcome.cost)


@dataclass(frozen=True)
class FlowOptions:
    """``formulation``: ``connected`` (exact: integer flows + single-commodity connectivity)
    or ``thesis`` (Eq. 3.3-3.6 as printed; not a valid model, kept for comparison)."""

    formulation: Literal["connected", "thesis"] = "connected"


class FlowModelSolver(_ItinerarySolver):
    """The flow model of thesis §3.2.1.2 on the original graph, on a MILP backend."""

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        graph = prepared.mission.graph
        mission = prepared.mission
        backend = self.components.backend
        outcome, seconds = _timed(
            solve_flow_model, graph.n, graph.arc_tails, graph.arc_heads, graph.arc_weights,
            mission.start_index, mission.dest_index, mission.required_indices,
            context.deadline, backend=backend.name if backend is not None else "highs",
            formulation=self.config.formulation)
        stats = {**outcome.stats, "search_seconds": seconds}
        if outcome.path is None:
            return unknown_result(prepared, stats, "the MILP backend returned no walk")
        return path_result(prepared, outcome.path, proven=outcome.proven_optimal,
                           bound=outcome.bound, stats=stats,
                           solver_cost=outcome.cost if self.config.formulation == "connected"
                           else None)


class ClosureMilpSolver(_ItinerarySolver):
    """Subtour-cut MILP on the metric closure of the terminals, for many mandatory nodes."""

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        incumbent, heuristic_seconds = self.initial_incumbent(prepared, context)
        solution, seconds = _timed(solve_closure_milp, prepared.costs, context.deadline,
                                   initial=incumbent)
        return self.finish(prepared, solution, {"search_seconds": seconds,
                                                "heuristic_seconds": heuristic_seconds})


@dataclass(frozen=True)
class AutomaticOptions:
    """``dp_up_to``: largest number of mandatory nodes solved by Held-Karp; above it the
    closure MILP runs (both exact; the switch point is where the MILP becomes faster)."""

    dp_up_to: int = 12

    def __post_init__(self) -> None:
        if not 0 <= self.dp_up_to <= 25:
            raise ValueError(f"dp_up_to must be within 0..25, got {self.dp_up_to}")


class AutomaticSolver(_ItinerarySolver):
    """Picks the fastest exact solver for the instance's size (measured: docs/benchmarks.md)."""

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        if prepared.k <= self.config.dp_up_to:
            solution, seconds = _timed(held_karp, prepared.costs, context.deadline)
            chosen = "dp"
        else:
            solution, seconds = _timed(solve_closure_milp, prepared.costs, context.deadline)
            chosen = "closure_milp"
        result = self.finish(prepared, solution, {"search_seconds": seconds})
        result.stats["chosen_solver"] = chosen
        return result

