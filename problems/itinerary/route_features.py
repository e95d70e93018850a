"""The names of the route constraints a mission may use (thesis §7.2, future work 1),
as instance features (``ProblemSpec.instance_features``) that solvers declare in
``SolverSpec.supports``.

Why a module of its own: the plugins of the itinerary and of the multi-criteria
itinerary register which solvers honour which constraints, and registering must import
no numpy (:mod:`.constraints`, which checks and applies the constraints, does).
"""

from __future__ import annotations

EXCLUDED_NODES = "excluded_nodes"
EXCLUDED_EDGES = "excluded_edges"
MAX_CROSSINGS = "max_crossings"
ROUTE_FEATURES = (EXCLUDED_NODES, EXCLUDED_EDGES, MAX_CROSSINGS)

#: What every itinerary solver supports: the exclusions, through the routing graph
#: (only the flow model also honours the crossing limits).
EXCLUSIONS = (EXCLUDED_NODES, EXCLUDED_EDGES)
