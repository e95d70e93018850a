"""The probed start of PCMCO (thesis §5.2.3): a walk made of Dijkstra paths on
*predicted preferences*, given to the flow MILP as its incumbent and cutoff.

The preference of an edge is its distance inflated by its predicted failure,
``d_e (2 - p_e)`` (twice as long when the vehicle surely fails, as long when it surely
succeeds): a quick walk that already leans towards autonomous edges.  The mandatory
nodes are visited in nearest-neighbour order of the preference costs.  The walk is a
valid itinerary, so its distance bounds the optimum from above; the MILP proves or
beats it (it never changes the answer, only the search).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from maneuver.problems.multicriteria.criteria import walk_criteria
from maneuver.problems.multicriteria.model import MulticriteriaMission


def preference_walk(instance: MulticriteriaMission, edge_probability: np.ndarray
                    ) -> tuple[list[int], float] | None:
    """``(walk of node indices, its distance)``, or ``None`` when a terminal cannot be
    reached."""
    mission = instance.mission
    graph = mission.routing_graph  # the terrain without the excluded nodes and edges
    probability = np.asarray(edge_probability)
    if mission.constraints:
        probability = probability[mission.routing.edges]
    preference = graph.edge_weights * (2.0 - probability)
    matrix = csr_matrix((preference, (graph.edge_tails, graph.edge_heads)),
                        shape=(graph.n, graph.n))
    terminals = [mission.start_index, *mission.required_indices.tolist()]
    costs, predecessors = dijkstra(matrix, directed=False, indices=terminals,
                                   return_predecessors=True)
    row = {node: i for i, node in enumerate(terminals)}
    order, here, left = [], mission.start_index, set(mission.required_indices.tolist())
    while left:
        nxt = min(left, key=lambda v: (costs[row[here], v], v))
        if not np.isfinite(costs[row[here], nxt]):
            return None
        order.append(nxt)
        left.discard(nxt)
        here = nxt
    if not np.isfinite(costs[row[here], mission.dest_index]):
        return None
    walk = [mission.start_index]
    for target in [*order, mission.dest_index]:
        leg = []
        node = target
        source = row[walk[-1]]
        while node != walk[-1]:
            leg.append(node)
            node = int(predecessors[source, node])
        walk.extend(reversed(leg))
    distance, _ = walk_criteria(instance, walk, edge_probability)
    return walk, distance
