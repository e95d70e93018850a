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

from maneuver.errors import ConfigError
from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.paths.path_table import OutOfTime
from maneuver.problems.itinerary.paths.prepared import PreparedMission, prepare
from maneuver.problems.itinerary.paths.terminals import OrderSolution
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
        result = self._solve(mission, context)
        if mission.origin:  # the map's facts, the points snapped to nodes
            result.stats.update(mission.origin)
        return result

    def _solve(self, mission: Mission, context: SolveContextLike) -> Result:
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
        proposals, seconds = self.heuristic_proposals(prepared, context)
        best: OrderSolution | None = None
        for proposal in proposals:
            if proposal is not None and (best is None or proposal.cost < best.cost):
                best = proposal
        return best, seconds

    def heuristic_proposals(self, prepared: PreparedMission, context: SolveContextLike
                            ) -> tuple[list[OrderSolution | None], float]:
        """Each stack heuristic's order (in stack order; ``None`` where it gave none),
        improvements reported as incumbents, and the seconds they all took (a learned
        heuristic's inference included: it runs inside the solve)."""
        started = time.perf_counter()
        best = float("inf")
        proposals: list[OrderSolution | None] = []
        for heuristic in self.components.heuristics:
            proposal = heuristic.prepare(prepared).propose(context.deadline)
            proposals.append(proposal)
            if proposal is not None and proposal.cost < best:
                best = proposal.cost
                context.report_incumbent(proposal.cost, heuristic.name)
        return proposals, time.perf_counter() - started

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
    last node and visited set (exact; off by default to match the thesis' B&B).

    ``children``: ``nearest`` explores a node's children by increasing terminal cost;
    ``heuristic`` by their rank in the FIRST stack heuristic's order (e.g. the GCN's,
    §3.3.4), nearest among equal ranks.  The ranks are computed once per mission, so
    the model stays out of the tree; the answer is the same optimum either way.
    """

    dominance: bool = False
    children: Literal["nearest", "heuristic"] = "nearest"

    def __post_init__(self) -> None:
        if self.children not in ("nearest", "heuristic"):
            raise ValueError(f"children must be 'nearest' or 'heuristic', "
                             f"got {self.children!r}")


def order_ranks(k: int, order: tuple[int, ...]) -> list[int]:
    """Rank of each terminal ``1..k`` (index ``t - 1``) in ``order``; ``k`` where absent."""
    ranks = [k] * k
    for position, terminal in enumerate(order):
        ranks[int(terminal) - 1] = position
    return ranks


class BranchAndBoundSolver(ItinerarySolver):
    """Depth-first B&B over the mandatory search tree (thesis §3.3.4)."""

    def __init__(self, config: Any, components: SolverComponents) -> None:
        super().__init__(config, components)
        if config.children == "heuristic" and not components.heuristics:
            raise ConfigError("children = 'heuristic' ranks children by the first "
                              "[[heuristics]]; the stack names none",
                              field="solver.children", value=config.children)

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        proposals, heuristic_seconds = self.heuristic_proposals(prepared, context)
        found = [p for p in proposals if p is not None]
        incumbent = min(found, key=lambda p: p.cost) if found else None
        ranks = None
        if self.config.children == "heuristic" and proposals and proposals[0] is not None:
            ranks = order_ranks(prepared.k, proposals[0].order)
        component = self.components.bound
        started = time.perf_counter()
        node_bound = component.prepare(prepared) if component is not None else None
        bound_seconds = time.perf_counter() - started
        solution, seconds = timed(
            solve_branch_and_bound, prepared.costs, context.deadline, incumbent=incumbent,
            bound=node_bound, dominance=self.config.dominance, child_ranks=ranks)
        return self.finish(prepared, solution, {
            "search_seconds": seconds, "heuristic_seconds": heuristic_seconds,
            "bound_prepare_seconds": bound_seconds,
            "bound_name": component.name if component is not None else "none",
            "initial_upper_bound": incumbent.cost if incumbent else None,
            **_proposal_stats(proposals)})


def _proposal_stats(proposals: list[OrderSolution | None]) -> dict[str, Any]:
    """What the heuristics reported about themselves (e.g. a model's inference seconds)."""
    stats: dict[str, Any] = {}
    for proposal in proposals:
        if proposal is not None:
            stats.update({key: value for key, value in proposal.stats.items()
                          if key.startswith("inference")})
    return stats


@dataclass(frozen=True)
class AStarOptions:
    """``heuristic``: ``mst`` (thesis §3.3.5) or ``zero`` (Dijkstra on the planning domain).

    With a value estimator in ``[[heuristics]]`` (``gcn_value``, solver
    ``astar_guided``) the estimator is ``h`` and ``heuristic`` is not used.
    """

    heuristic: Literal["mst", "zero"] = "mst"


#: Stats note of a result whose ``h`` was learned (thesis §4.2).
LEARNED_H_NOTE = ("h is a learned value estimate (not admissible): the walk is feasible, "
                  "its optimality is not proven")


class AStarSolver(ItinerarySolver):
    """Forward A* over the planning domain of thesis Table 3.4.

    A stack heuristic that estimates values (a component with ``estimates_values``,
    e.g. ``gcn_value`` of §4.2) replaces ``h``: A* then returns a ``feasible`` walk,
    never an ``optimal`` one, as a learned ``h`` is not admissible.
    """

    def __init__(self, config: Any, components: SolverComponents) -> None:
        super().__init__(config, components)
        estimators = [h for h in components.heuristics if getattr(h, "estimates_values", False)]
        others = [h.name for h in components.heuristics if h not in estimators]
        if others or len(estimators) > 1:
            raise ConfigError("A* takes at most one [[heuristics]], a value estimator "
                              f"(e.g. 'gcn_value'); got {[h.name for h in components.heuristics]}",
                              field="heuristics")
        self.estimator = estimators[0] if estimators else None

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        graph = prepared.mission.routing_graph
        mission = prepared.mission
        started = time.perf_counter()
        learned = None
        if self.estimator is not None:
            learned = self.estimator.prepare(prepared)
        try:  # every node's cost to the terminals: O(n·k), no n x n matrix
            to_targets = (prepared.paths.distances_to(prepared.terminals[1:], context.deadline)
                          if self.config.heuristic == "mst" and learned is None else None)
        except OutOfTime as stop:
            return unknown_result(prepared, {"search_seconds": time.perf_counter() - started},
                                  str(stop))
        outcome = astar_planning_domain(
            graph.out_indptr, graph.out_indices, graph.out_weights, None,
            mission.start_index, mission.dest_index, mission.required_indices,
            context.deadline, heuristic=self.config.heuristic, to_targets=to_targets,
            closure=prepared.costs, estimator=learned)
        stats = {**outcome.stats, "search_seconds": time.perf_counter() - started}
        if learned is not None:
            stats["note"] = LEARNED_H_NOTE
            stats["heuristic"] = self.estimator.name
            stats["inference_seconds"] = getattr(learned, "inference_seconds", None)
        if outcome.path is None:
            return unknown_result(prepared, stats,
                                  "the budget ran out before any solution was found")
        return path_result(prepared, outcome.path, proven=outcome.proven_optimal,
                           bound=None if learned is not None else outcome.bound, stats=stats,
                           solver_cost=outcome.cost)
