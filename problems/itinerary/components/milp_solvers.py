"""The MILP-based itinerary solvers as stack components: flow model, closure MILP, auto.

They build their models on the MILP backend the stack names (``[backend]``, or the
solver's ``default_backend``): ``self.components.backend`` is an object of the
:class:`~maneuver.plugins.backends.milp.MilpBackend` interface, handed to the solver
cores as is.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from maneuver.errors import ConfigError
from maneuver.plugins.backends.milp import MilpBackend
from maneuver.problems.itinerary.components.solvers import ItinerarySolver, timed
from maneuver.problems.itinerary.prepared import PreparedMission
from maneuver.problems.itinerary.results import path_result, unknown_result
from maneuver.problems.itinerary.solvers.closure_milp import solve_closure_milp
from maneuver.problems.itinerary.solvers.flow import solve_flow_model
from maneuver.problems.itinerary.solvers.held_karp import held_karp
from maneuver.protocols import SolveContextLike
from maneuver.result import Result
from maneuver.stack import SolverComponents


@dataclass(frozen=True)
class FlowOptions:
    """``formulation``: ``connected`` (exact: integer flows + single-commodity connectivity)
    or ``thesis`` (Eq. 3.3-3.6 as printed; not a valid model, kept for comparison)."""

    formulation: Literal["connected", "thesis"] = "connected"


class MilpSolver(ItinerarySolver):
    """An itinerary solver that builds its models on the stack's MILP backend."""

    def __init__(self, config: Any, components: SolverComponents) -> None:
        super().__init__(config, components)
        if components.backend is None:
            # a stack always builds one: these solvers declare a default_backend.
            raise ConfigError(f"{type(self).__name__} needs a MILP backend in its "
                              "components (build it through a stack)", field="backend")
        self.backend: MilpBackend = components.backend


class FlowModelSolver(MilpSolver):
    """The flow model of thesis §3.2.1.2 on the original graph, on a MILP backend."""

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        graph = prepared.mission.graph
        mission = prepared.mission
        outcome, seconds = timed(
            solve_flow_model, graph.n, graph.arc_tails, graph.arc_heads, graph.arc_weights,
            mission.start_index, mission.dest_index, mission.required_indices,
            context.deadline, self.backend, formulation=self.config.formulation)
        stats = {**outcome.stats, "search_seconds": seconds}
        if outcome.path is None:
            return unknown_result(prepared, stats, "the MILP backend returned no walk")
        return path_result(prepared, outcome.path, proven=outcome.proven_optimal,
                           bound=outcome.bound, stats=stats,
                           solver_cost=outcome.cost if self.config.formulation == "connected"
                           else None)


class ClosureMilpSolver(MilpSolver):
    """Subtour-cut MILP on the metric closure of the terminals, for many mandatory nodes."""

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        incumbent, heuristic_seconds = self.initial_incumbent(prepared, context)
        solution, seconds = timed(solve_closure_milp, prepared.costs, context.deadline,
                                   self.backend, initial=incumbent)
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


class AutomaticSolver(MilpSolver):
    """Picks the fastest exact solver for the instance's size (measured: docs/benchmarks.md)."""

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        if prepared.k <= self.config.dp_up_to:
            solution, seconds = timed(held_karp, prepared.costs, context.deadline)
            chosen = "dp"
        else:
            solution, seconds = timed(solve_closure_milp, prepared.costs, context.deadline,
                                      self.backend)
            chosen = "closure_milp"
        result = self.finish(prepared, solution, {"search_seconds": seconds})
        result.stats["chosen_solver"] = chosen
        return result

