"""The DTNU stack adapters: the R-TDC tree search of
:mod:`maneuver.problems.dtnu.solvers` as a solver component, and its child orders
(thesis §6.2.3)."""
