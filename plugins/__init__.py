"""Components reusable across problems: backends, learning, executors.

A plugin never imports a problem.  "thesis §..." in this package refers to
K. Osanlou, *Learning off-road maneuver plans for autonomous vehicles*,
PhD thesis, Université PSL (Paris-Dauphine), 2021.
"""
