"""The itinerary's solver cores: pure functions of a terminal matrix or a graph.

Held-Karp, the branch and bound of thesis §3.3.4 with its bounds, A* on the planning
domain (§3.3.5), the flow model (§3.2.1.2) and the closure MILP, local search.  They
know nothing of stacks; :mod:`maneuver.problems.itinerary.components` adapts them.

"thesis" means K. Osanlou, *Learning off-road maneuver plans for autonomous vehicles*,
PhD thesis, Université PSL (Paris-Dauphine), 2021.
"""
