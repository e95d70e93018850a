"""The itinerary problem's stack components: solvers, bounds, heuristics (thesis ch. 3).

The pure algorithms are in :mod:`maneuver.problems.itinerary.solvers`; these
classes adapt them to the framework (prepare the mission, honour the budget, build
the ``Result``).

"thesis" means K. Osanlou, *Learning off-road maneuver plans for autonomous
vehicles*, PhD thesis, Université PSL (Paris-Dauphine), 2021.
"""
