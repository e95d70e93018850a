"""Exact enumeration of the walks of a small mission, for tests and brute force only.

Every walk ``start -> dest`` of at most ``max_steps`` edges that visits every mandatory
node is enumerated depth first (exponential: a few thousand walks on graphs of under
ten nodes), and its non-dominated ``(distance, expected interventions)`` points kept.
Why bounded: a walk may repeat edges, so the set of walks is infinite; a bound of
``(|M| + 1)(n - 1)`` steps holds every Pareto-optimal criterion vector (each is
reached by ``|M| + 1`` simple segments, planning.py's argument), and smaller bounds
are fine when the front's walks are known to be short.
"""

from __future__ import annotations

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.multicriteria.model import MulticriteriaMission
from maneuver.problems.multicriteria.solvers.planning import PlanPoint, non_dominated

#: Refuse enumerations beyond this many walks (it is a test tool).
MAX_WALKS = 2_000_000


def enumerate_walks(instance: MulticriteriaMission, edge_probability: np.ndarray,
                    max_steps: int) -> list[PlanPoint]:
    """Every valid walk of at most ``max_steps`` edges, with its criteria: on the
    mission's routing graph (no excluded node or edge), no edge crossed more often than
    its limit (itinerary ``constraints``)."""
    mission = instance.mission
    graph = mission.routing_graph
    terrain_edge = (np.asarray(mission.routing.edges) if mission.constraints
                    else np.arange(graph.m))
    limits = mission.routing.edge_limits if mission.constraints else None
    required = set(mission.required_indices.tolist())
    neighbours = [[] for _ in range(graph.n)]
    for k, (t, h) in enumerate(zip(graph.edge_tails.tolist(), graph.edge_heads.tolist(),
                                   strict=True)):
        cost_d = float(graph.edge_weights[k])
        cost_q = 1.0 - float(edge_probability[terrain_edge[k]])
        neighbours[t].append((h, k, cost_d, cost_q))
        neighbours[h].append((t, k, cost_d, cost_q))
    left = (np.full(graph.m, np.iinfo(np.int64).max, dtype=np.int64) if limits is None
            else np.where(np.isfinite(limits), limits, np.iinfo(np.int64).max).astype(np.int64))
    found: list[PlanPoint] = []
    walk = [mission.start_index]
    counter = [0]

    def visit(node: int, distance: float, interventions: float, missing: frozenset) -> None:
        counter[0] += 1
        if counter[0] > MAX_WALKS:
            raise InputError("too many walks to enumerate; lower max_steps",
                             field="max_steps", value=max_steps)
        if node == mission.dest_index and not missing:
            found.append(PlanPoint(list(walk), distance, interventions))
        if len(walk) > max_steps:
            return
        for nxt, edge, cost_d, cost_q in neighbours[node]:
            if left[edge] <= 0:
                continue
            left[edge] -= 1
            walk.append(nxt)
            visit(nxt, distance + cost_d, interventions + cost_q, missing - {nxt})
            walk.pop()
            left[edge] += 1

    visit(mission.start_index, 0.0, 0.0, frozenset(required - {mission.start_index}))
    return found


def enumerated_front(instance: MulticriteriaMission, edge_probability: np.ndarray,
                     max_steps: int) -> list[PlanPoint]:
    """The non-dominated points of :func:`enumerate_walks`, shortest first."""
    return non_dominated(enumerate_walks(instance, edge_probability, max_steps))
