"""Problem-agnostic backends for difference constraints (STN and DTN, thesis §2.6).

"Thesis" in this package means K. Osanlou, *Learning off-road maneuver plans for
autonomous vehicles*, PhD thesis, Université PSL (Paris-Dauphine), 2021.

- :mod:`.time_values`: exact times (:data:`Time`) and the one converter :func:`to_time`;
- :mod:`.model`: exact types (:class:`Difference`, :class:`DTN`, :class:`DTNSolution`);
- :mod:`.stn`: simple temporal networks, exactly (negative cycles, minimal network);
- :mod:`.milp`: disjunctive networks by a big-M MILP on HiGHS (as the thesis does for
  the DTN leaves of the R-TDC search, §6.2.2.1), verified exactly;
- :mod:`.sat`: disjunctive networks by lazy SAT modulo difference logic (python-sat);
- :mod:`.dispatch`: :func:`solve_dtn`, choosing among them.
"""

from __future__ import annotations

from maneuver.plugins.backends.temporal.dispatch import solve_dtn
from maneuver.plugins.backends.temporal.model import DTN, Difference, DTNSolution
from maneuver.plugins.backends.temporal.stn import minimal_network, solve_stn
from maneuver.plugins.backends.temporal.time_values import Time, to_time

__all__ = [
    "DTN",
    "DTNSolution",
    "Difference",
    "Time",
    "minimal_network",
    "solve_dtn",
    "solve_stn",
    "to_time",
]
