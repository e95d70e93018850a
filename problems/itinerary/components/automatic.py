"""The default itinerary solver ``auto``: the best shipped method for the instance.

What it runs, by the instance (the sizes come from the benchmarks of
docs/benchmarks.md, "Itinerary" and "hundreds of mandatory nodes"):

- **up to** ``dp_up_to`` **mandatory nodes**: Held-Karp (thesis §3.3.5), exact in
  milliseconds;
- **below** ``improve_from``: the closure MILP (§3.3.4 reduction, subtour cuts) from
  nearest neighbour + 2-opt, which proves these sizes in well under a second;
- **more**: the stack's start orders and improvers first (the default stack names
  fast-tsp's compiled local search, with the pure-Python one as its ``fallback``
  where the ``fast`` extra is absent: the result's ``substitutions`` says so), for
  at most ``improve_share`` of the budget and ``improve_seconds_per_node`` per
  mandatory node; then the closure MILP from that order (§4.3: the local search's
  order as incumbent and cutoff) until it proves the optimum or the budget ends.
  The bound is anytime: the LP rounds that finished give it, and before the first
  the instant ``zeta`` / spanning-tree bound does.
- **a terminal matrix past the budget** (from ``candidates_from`` mandatory nodes,
  where the matrix's rows would take more than ``matrix_share`` of the time left,
  :func:`~maneuver.problems.itinerary.components.large_missions.wants_candidate_legs`):
  the order searched on exact candidate legs, the walk priced exactly and the bound
  from the graph's regions
  (:mod:`~maneuver.problems.itinerary.components.large_missions`);
- **crossing limits** (``max_crossings``, ``edge_max_crossings``): the closure
  optimum first, which no walk within the limits can beat; when its walk already
  respects the limits it is the answer, proven.  Otherwise the best-first branching
  of :mod:`~maneuver.problems.itinerary.components.limit_branching` on the edges it
  crosses too often (exact).  Only where that hands over (a limit above two
  crossings on an edge it must branch on) is the walk repaired
  (:mod:`~maneuver.problems.itinerary.components.limit_repair`) into the incumbent and
  cutoff of the flow model on the graph with the limits as rows (§3.2.1.2), the
  closure bound kept when it is the better one.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

from maneuver.budget import Budget, Deadline
from maneuver.problems.itinerary.components.heuristics import share_of
from maneuver.problems.itinerary.components.large_missions import (
    solve_on_candidates,
    wants_candidate_legs,
)
from maneuver.problems.itinerary.components.limit_branching import solve_within_limits
from maneuver.problems.itinerary.components.limit_repair import repaired_walk
from maneuver.problems.itinerary.components.local_solver import (
    certified_order,
    improved_order,
)
from maneuver.problems.itinerary.components.milp_solvers import MilpSolver, crossing_limits
from maneuver.problems.itinerary.components.solvers import timed
from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.paths.path_table import OutOfTime
from maneuver.problems.itinerary.paths.prepared import PreparedMission
from maneuver.problems.itinerary.paths.reduction import expand_order
from maneuver.problems.itinerary.paths.terminals import OrderSolution
from maneuver.problems.itinerary.results import (
    infeasible_result,
    out_of_time_result,
    path_result,
    unknown_result,
)
from maneuver.problems.itinerary.solvers.closure_milp import solve_closure_milp
from maneuver.problems.itinerary.solvers.flow import solve_flow_model
from maneuver.problems.itinerary.solvers.held_karp import held_karp
from maneuver.protocols import SolveContextLike
from maneuver.result import Result

__all__ = ["AutomaticOptions", "AutomaticSolver"]

#: Share of the budget the closure stage of a mission with crossing limits may take
#: before the branching (or the flow model) gets the rest.
CLOSURE_SHARE_WITH_LIMITS = 0.5
#: Share of what is left that the repair of a closure walk breaking the limits may take.
REPAIR_SHARE = 0.2


@dataclass(frozen=True)
class AutomaticOptions:
    """``dp_up_to``: largest number of mandatory nodes solved by Held-Karp;
    ``improve_from``: from this many mandatory nodes on, the stack's improvers run
    before the closure MILP; ``improve_share``: most of the remaining budget they
    get; ``improve_seconds_per_node``: their seconds per mandatory node (the whole
    allowance when the solve has no time limit); ``candidates_from``: from this many
    mandatory nodes on, a terminal matrix whose rows would take more than
    ``matrix_share`` of the remaining budget is replaced by candidate legs (module
    docstring)."""

    dp_up_to: int = 12
    improve_from: int = 150
    improve_share: float = 0.5
    improve_seconds_per_node: float = 0.003
    candidates_from: int = 1000
    matrix_share: float = 0.5

    def __post_init__(self) -> None:
        if not 0 <= self.dp_up_to <= 25:
            raise ValueError(f"dp_up_to must be within 0..25, got {self.dp_up_to}")
        if isinstance(self.improve_from, bool) or not isinstance(self.improve_from, int) \
                or self.improve_from < 0:
            raise ValueError(f"improve_from must be a non-negative integer, "
                             f"got {self.improve_from!r}")
        if not 0 < self.improve_share < 1:
            raise ValueError(f"improve_share must be in (0, 1), got {self.improve_share}")
        if isinstance(self.candidates_from, bool) or not isinstance(self.candidates_from, int) \
                or self.candidates_from < 2:
            raise ValueError(f"candidates_from must be an integer >= 2, "
                             f"got {self.candidates_from!r}")
        if not 0 < self.matrix_share <= 1:
            raise ValueError(f"matrix_share must be in (0, 1], got {self.matrix_share}")
        if not (math.isfinite(self.improve_seconds_per_node)
                and self.improve_seconds_per_node > 0):
            raise ValueError(f"improve_seconds_per_node must be positive, "
                             f"got {self.improve_seconds_per_node}")


class AutomaticSolver(MilpSolver):
    """Picks the best shipped method for the instance (see the module docstring)."""

    def _solve(self, mission: Mission, context: SolveContextLike) -> Result:
        """Candidate legs where the terminal matrix would not fit the budget and a
        stack heuristic orders tour matrices (``tour_of_matrix``: ``fast_tsp``); the
        matrix's path otherwise."""
        orderer = next((h for h in self.components.heuristics
                        if callable(getattr(h, "tour_of_matrix", None))), None)
        if orderer is not None and crossing_limits(mission) is None:
            options = self.config
            try:
                if wants_candidate_legs(mission, context.deadline, options.candidates_from,
                                        options.matrix_share):
                    return solve_on_candidates(mission, context, orderer)
            except OutOfTime as stop:
                return out_of_time_result(stop)
        return super()._solve(mission, context)

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        if crossing_limits(prepared.mission) is not None:
            return self._within_limits(prepared, context)
        solution, stats = self._closure_optimum(prepared, context, context.deadline)
        return self.finish(prepared, solution, stats)

    def _closure_optimum(self, prepared: PreparedMission, context: SolveContextLike,
                         deadline: Deadline) -> tuple[OrderSolution, dict[str, Any]]:
        """The best order on the terminal matrix within ``deadline``, and its stats."""
        k = prepared.k
        if k <= self.config.dp_up_to:
            solution, seconds = timed(held_karp, prepared.costs, deadline)
            return solution, {"search_seconds": seconds, "chosen_solver": "dp"}
        if k < self.config.improve_from or not self.components.heuristics:
            solution, seconds = timed(solve_closure_milp, prepared.costs, deadline,
                                      self.backend)
            return solution, {"search_seconds": seconds, "chosen_solver": "closure_milp"}
        return self._improve_then_prove(prepared, context, deadline)

    def _improve_then_prove(self, prepared: PreparedMission, context: SolveContextLike,
                            deadline: Deadline) -> tuple[OrderSolution, dict[str, Any]]:
        options = self.config
        allowance = options.improve_seconds_per_node * prepared.k
        remaining = deadline.remaining()
        if math.isfinite(remaining):
            allowance = min(allowance, options.improve_share * remaining)
        started = time.perf_counter()
        best, stats = improved_order(self.components.heuristics, prepared, context,
                                     Budget(time_limit=max(1e-3, allowance)).start())
        stats["search_seconds"] = time.perf_counter() - started
        stats["chosen_solver"] = "local_then_closure_milp"
        if best is None:
            return OrderSolution((), math.inf, False, -math.inf, {}), stats
        within = _SubContext(context, deadline)
        return certified_order(prepared, best, within, self.backend, stats, prove=True), stats

    def _within_limits(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        """Crossing limits: the closure optimum when its walk respects them, else the
        branching, else the flow model with the limits as rows (module docstring)."""
        mission = prepared.mission
        closure_deadline = share_of(context.deadline, CLOSURE_SHARE_WITH_LIMITS)
        closure, stats = self._closure_optimum(prepared, context, closure_deadline)
        lower = closure.cost if closure.proven_optimal else closure.bound
        if len(closure.order) == prepared.k:
            walk = expand_order(mission, prepared.paths, closure.order)
            broken = mission.routing.crossings_within_limits(walk)
            if broken is None:
                stats["limits"] = "the closure walk respects them"
                return path_result(prepared, walk, proven=closure.proven_optimal,
                                   bound=lower, stats=stats)
            stats["closure_walk_breaks"] = broken
            branched = self._branch(prepared, context, walk, lower, stats)
            if branched is not None:
                return branched
            started = time.perf_counter()
            incumbent = repaired_walk(mission, walk,
                                      share_of(context.deadline, REPAIR_SHARE))
            stats["repair_seconds"] = time.perf_counter() - started
            if incumbent is not None:
                stats["repaired_cost"] = incumbent[1]
                if incumbent[1] <= lower + 1e-9 * max(1.0, abs(lower)):
                    stats["limits"] = "the repaired walk meets the closure bound"
                    return path_result(prepared, incumbent[0], proven=True, bound=lower,
                                       stats=stats, solver_cost=incumbent[1])
        else:
            incumbent = None
        graph = mission.routing_graph
        outcome, seconds = timed(
            solve_flow_model, graph.n, graph.arc_tails, graph.arc_heads, graph.arc_weights,
            mission.start_index, mission.dest_index, mission.required_indices,
            context.deadline, self.backend, incumbent=incumbent,
            crossing_limits=crossing_limits(mission))
        stats.update({"flow_" + key: value for key, value in outcome.stats.items()})
        stats["flow_seconds"] = seconds
        stats["chosen_solver"] = f"{stats['chosen_solver']}_then_flow"
        if outcome.path is None:
            if outcome.stats.get("status") in ("infeasible", "infeasible_or_unbounded"):
                return infeasible_result(prepared, "no walk visits every mandatory node "
                                         "within the crossing limits (the flow MILP is "
                                         "infeasible)", stats)
            result = unknown_result(prepared, stats, "the budget ran out before the flow "
                                    "model found a walk within the crossing limits")
            if math.isfinite(lower):  # still proven: no walk within the limits is cheaper
                result.bound = lower
            return result
        bound = max(outcome.bound, lower) if math.isfinite(lower) else outcome.bound
        proven = outcome.proven_optimal or bound >= outcome.cost - 1e-9 * max(1.0, outcome.cost)
        return path_result(prepared, outcome.path, proven=proven, bound=bound, stats=stats,
                           solver_cost=outcome.cost)

    def _branch(self, prepared: PreparedMission, context: SolveContextLike,
                walk: list[int], lower: float, stats: dict[str, Any]) -> Result | None:
        """The branching of :mod:`~maneuver.problems.itinerary.components.limit_branching`
        from the closure walk; ``None`` when it leaves the answer to the flow model (a
        limit above two crossings on an edge it must branch on, or no walk found)."""
        started = time.perf_counter()
        outcome = solve_within_limits(prepared.mission, context.deadline, self.backend,
                                      walk, lower)
        stats.update(branching_nodes=outcome.nodes,
                     branching_seconds=time.perf_counter() - started)
        if outcome.unsupported:
            return None
        bound = max(outcome.bound, lower) if math.isfinite(lower) else outcome.bound
        stats["chosen_solver"] = f"{stats['chosen_solver']}_then_branching"
        if outcome.path is not None:
            proven = outcome.proven_optimal or \
                outcome.cost <= bound + 1e-9 * max(1.0, abs(outcome.cost))
            return path_result(prepared, outcome.path, proven=proven, bound=bound,
                               stats=stats, solver_cost=outcome.cost)
        if outcome.proven_optimal:  # every branch closed without a walk: a proof
            return infeasible_result(prepared, "no walk visits every mandatory node "
                                     "within the crossing limits (every branch on the "
                                     "edges crossed too often is empty)", stats)
        if context.deadline.expired():
            result = unknown_result(prepared, stats, "the budget ran out before a walk "
                                    "within the crossing limits was found")
            result.bound = bound if math.isfinite(bound) else None
            return result
        return None


class _SubContext:
    """A solve context whose deadline is a share of the solve's (events forwarded)."""

    def __init__(self, context: SolveContextLike, deadline: Deadline) -> None:
        self._context = context
        self.deadline = deadline

    def report_incumbent(self, objective: float, source: str) -> None:
        self._context.report_incumbent(objective, source)
