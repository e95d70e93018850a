"""A walk within crossing limits from the closure, by penalising the edges it overuses.

Why: the flow model (thesis §3.2.1.2) that proves an optimum within crossing limits
finds no walk at all within seconds on 1,000-node terrains when it starts from
nothing; given a walk that respects the limits, its cost is the cutoff and the
search only has to close the gap to the closure bound (§3.3.4: the closure optimum
is a lower bound on every walk within the limits).  The repair re-solves the
terminal ordering on the routing graph with every edge the walk crosses too often
made dearer (by the walk's cost, so that a second crossing costs more than any
detour), until a walk respects the limits or the rounds run out.  The walk it
returns is priced in the true weights and checked by the routing view's own count.
"""

from __future__ import annotations

import numpy as np

from maneuver.budget import Deadline
from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.paths.path_table import OutOfTime
from maneuver.problems.itinerary.paths.reduction import terminal_nodes
from maneuver.problems.itinerary.paths.terminal_paths import TerminalPaths
from maneuver.problems.itinerary.solvers.held_karp import held_karp
from maneuver.problems.itinerary.solvers.heuristics import nearest_neighbour_two_opt

__all__ = ["REPAIR_ROUNDS", "repaired_walk"]

#: Penalised re-solves tried before the flow model starts without a walk.
REPAIR_ROUNDS = 8
#: Largest number of mandatory nodes ordered exactly (Held-Karp) in a repair round.
EXACT_ORDER_UP_TO = 12


def repaired_walk(mission: Mission, walk: list[int], deadline: Deadline
                  ) -> tuple[list[int], float] | None:
    """A walk of ``mission`` within its crossing limits, and its true cost, grown
    from ``walk`` (one that breaks them); ``None`` when the rounds found none."""
    routing = mission.routing
    graph = routing.graph
    limits = routing.edge_limits
    if limits is None:
        return None
    weights = np.asarray(graph.edge_weights, dtype=np.float64)
    penalised = weights.copy()
    terminals = terminal_nodes(mission).tolist()
    for _ in range(REPAIR_ROUNDS):
        if deadline.expired():
            return None
        counts = routing.crossing_counts(walk)
        over = counts > limits
        if not over.any():
            return walk, float(counts @ weights)
        penalised[over] += float(counts @ weights)
        dearer = type(graph).from_arrays(graph.node_ids, graph.edge_tails, graph.edge_heads,
                                         penalised, directed=graph.directed)
        table = TerminalPaths(dearer)
        try:
            table.compute(terminals, deadline)
        except OutOfTime:
            return None
        costs = table.costs(np.array(terminals), np.array(terminals))
        if not np.isfinite(costs).all():
            return None
        k = len(terminals) - 2
        order = held_karp(costs, deadline).order if k <= EXACT_ORDER_UP_TO else \
            nearest_neighbour_two_opt(costs, deadline).order
        if len(order) != k:
            return None
        walk = table.walk([terminals[0], *(terminals[t] for t in order), terminals[-1]])
    return None
