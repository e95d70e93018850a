"""Solver backends: MILP (HiGHS), modeling layers, SAT, difference constraints."""
