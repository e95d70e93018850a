"""The MILP-based itinerary solvers as stack components: flow model and closure MILP
(the default solver ``auto`` is in :mod:`~maneuver.problems.itinerary.components.automatic`).

They build their models on the MILP backend the stack names (``[backend]``, or the
solver's ``default_backend``): ``self.components.backend`` is an object of the
:class:`~maneuver.plugins.backends.milp.MilpBackend` interface, handed to the solver
cores as is.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from maneuver.errors import ConfigError
from maneuver.plugins.backends.milp import MilpBackend
from maneuver.problems.itinerary.components.heuristics import share_of
from maneuver.problems.itinerary.components.solvers import ItinerarySolver, timed
from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.paths.prepared import PreparedMission
from maneuver.problems.itinerary.paths.reduction import expand_order
from maneuver.problems.itinerary.results import infeasible_result, path_result, unknown_result
from maneuver.problems.itinerary.solvers.closure_milp import solve_closure_milp
from maneuver.problems.itinerary.solvers.flow import solve_flow_model
from maneuver.protocols import SolveContextLike
from maneuver.result import Result
from maneuver.stack import SolverComponents


@dataclass(frozen=True)
class FlowOptions:
    """``formulation``: ``connected`` (exact: integer flows + single-commodity connectivity)
    or ``thesis`` (Eq. 3.3-3.6 as printed; not a valid model, kept for comparison).

    ``probing`` (thesis §3.2.4; needs ``[[heuristics]]`` and ``connected``): ``none``;
    ``incumbent``: the best heuristic order's walk is the incumbent and its cost the
    MILP's cutoff; ``first_node``: the thesis' probe: the model is first solved with
    the arc from the start to the first node of the FIRST heuristic's walk forced
    (within ``probe_share`` of the budget), and the probe's walk is the incumbent and
    cutoff of the full solve.  The answer is the same optimum in every mode.
    """

    formulation: Literal["connected", "thesis"] = "connected"
    probing: Literal["none", "incumbent", "first_node"] = "none"
    probe_share: float = 0.25

    def __post_init__(self) -> None:
        if self.probing not in ("none", "incumbent", "first_node"):
            raise ValueError(f"probing must be 'none', 'incumbent' or 'first_node', "
                             f"got {self.probing!r}")
        if self.probing != "none" and self.formulation != "connected":
            raise ValueError("probing needs formulation = 'connected'")
        if not 0 < self.probe_share < 1:
            raise ValueError(f"probe_share must be in (0, 1), got {self.probe_share}")


def crossing_limits(mission: Mission) -> tuple[np.ndarray, np.ndarray] | None:
    """``(edge_of_arc, edge_limits)`` of the mission's routing graph for
    :func:`~maneuver.problems.itinerary.solvers.flow.solve_flow_model`, or ``None``
    when no edge has a crossing limit (constraints.py)."""
    routing = mission.routing if mission.constraints else None
    if routing is None or routing.edge_limits is None:
        return None
    graph = routing.graph
    edges = np.arange(graph.m, dtype=np.int64)
    edge_of_arc = edges if graph.directed else np.concatenate([edges, edges])
    return edge_of_arc, routing.edge_limits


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
    """The flow model of thesis §3.2.1.2 on the original graph, on a MILP backend
    (with the probing of §3.2.4 when ``probing`` says so)."""

    def __init__(self, config: Any, components: SolverComponents) -> None:
        super().__init__(config, components)
        if config.probing != "none" and not components.heuristics:
            raise ConfigError(f"probing = {config.probing!r} needs a [[heuristics]] order "
                              "(e.g. 'gcn_order'); the stack names none",
                              field="solver.probing", value=config.probing)

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        graph = prepared.mission.routing_graph
        mission = prepared.mission
        started = time.perf_counter()
        incumbent, probe_stats = (self._probe(prepared, context)
                                  if self.config.probing != "none" else (None, {}))
        limits = crossing_limits(mission)
        if incumbent is not None and limits is not None:
            broken = mission.routing.crossings_within_limits(incumbent[0])
            if broken is not None:  # a walk of shortest paths may cross an edge too often
                probe_stats["incumbent_dropped"] = broken
                incumbent = None
        if limits is not None and self.config.formulation != "connected":
            raise ConfigError("crossing limits need formulation = 'connected'",
                              field="solver.formulation", value=self.config.formulation)
        outcome, seconds = timed(
            solve_flow_model, graph.n, graph.arc_tails, graph.arc_heads, graph.arc_weights,
            mission.start_index, mission.dest_index, mission.required_indices,
            context.deadline, self.backend, formulation=self.config.formulation,
            incumbent=incumbent, crossing_limits=limits)
        stats = {**outcome.stats, **probe_stats, "search_seconds": seconds,
                 "total_search_seconds": time.perf_counter() - started}
        if outcome.path is None:
            if limits is not None and outcome.stats.get("status") in (
                    "infeasible", "infeasible_or_unbounded"):  # x is bounded: infeasible
                return infeasible_result(prepared, "no walk visits every mandatory node "
                                         "within the crossing limits (the flow MILP is "
                                         "infeasible)", stats)
            return unknown_result(prepared, stats, "the MILP backend returned no walk")
        return path_result(prepared, outcome.path, proven=outcome.proven_optimal,
                           bound=outcome.bound, stats=stats,
                           solver_cost=outcome.cost if self.config.formulation == "connected"
                           else None)


    def _probe(self, prepared: PreparedMission, context: SolveContextLike
               ) -> tuple[tuple[list[int], float] | None, dict[str, Any]]:
        """The incumbent walk of the chosen probing mode, and what it cost."""
        proposals, heuristic_seconds = self.heuristic_proposals(prepared, context)
        stats: dict[str, Any] = {"probing": self.config.probing,
                                 "heuristic_seconds": heuristic_seconds}
        for proposal in proposals:
            if proposal is not None:
                stats.update({key: value for key, value in proposal.stats.items()
                              if key.startswith("inference")})
        # an order through unreachable terminals (directed graphs) has no walk
        found = [p for p in proposals if p is not None and math.isfinite(p.cost)]
        if not found:
            return None, stats
        mission = prepared.mission
        if self.config.probing == "incumbent":
            best = min(found, key=lambda p: p.cost)
            stats["initial_upper_bound"] = best.cost
            return (expand_order(mission, prepared.paths, best.order), best.cost), stats
        guide = found[0]
        walk = expand_order(mission, prepared.paths, guide.order)
        if len(walk) < 2:  # start = dest and nothing to visit: no first arc to force
            stats["initial_upper_bound"] = guide.cost
            return (walk, guide.cost), stats
        graph = mission.routing_graph
        probe, seconds = timed(
            solve_flow_model, graph.n, graph.arc_tails, graph.arc_heads, graph.arc_weights,
            mission.start_index, mission.dest_index, mission.required_indices,
            share_of(context.deadline, self.config.probe_share), self.backend,
            forced_first=walk[1], crossing_limits=crossing_limits(mission))
        stats.update({"probe_first_node": mission.graph.node_ids[walk[1]],
                      "probe_seconds": seconds, "probe_mip_nodes": probe.stats.get("mip_nodes"),
                      "probe_simplex_iterations": probe.stats.get("simplex_iterations"),
                      "probe_cost": probe.cost if probe.path is not None else None})
        if probe.path is None:  # the probe ran out of its share: the guide's walk instead
            stats["initial_upper_bound"] = guide.cost
            return (walk, guide.cost), stats
        stats["initial_upper_bound"] = probe.cost
        return (probe.path, probe.cost), stats


class ClosureMilpSolver(MilpSolver):
    """Subtour-cut MILP on the metric closure of the terminals, for many mandatory nodes."""

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        incumbent, heuristic_seconds = self.initial_incumbent(prepared, context)
        solution, seconds = timed(solve_closure_milp, prepared.costs, context.deadline,
                                   self.backend, initial=incumbent)
        return self.finish(prepared, solution, {"search_seconds": seconds,
                                                "heuristic_seconds": heuristic_seconds})
