"""Solver backends: MILP (HiGHS, cvxpy; the interface in :mod:`.milp`), and the
difference-constraint backends of :mod:`.temporal` (STN, DTN on HiGHS or SAT).

"thesis" means K. Osanlou, *Learning off-road maneuver plans for autonomous
vehicles*, PhD thesis, Université PSL (Paris-Dauphine), 2021.
"""
