"""Choosing a DTN backend (thesis §6.2.2.1: the DTN leaves of the R-TDC search).

``"auto"`` takes the STN fast path when no disjunction has two disjuncts or more,
and otherwise the lazy SAT backend when python-sat is installed, the MILP when it is
not.  Measured on random leaves (5-60 timepoints, 1.5 disjunctions of 1-3 disjuncts
per timepoint, half of them planted feasible, 30 leaves per size), mean ms per leaf,
MILP / SAT:

=====  ==========================  ======================
n      half the timepoints fixed   no timepoint fixed
=====  ==========================  ======================
5      0.6 / 0.4                   2.5 / 0.6
10     0.7 / 0.3                   5.3 / 0.8
20     2.5 / 0.6                   39 / 4.3
40     3.8 / 1.4                   212 / 44
60     4.0 / 2.8                   631 / 277
=====  ==========================  ======================

(SAT's worst leaf was also the smaller: 2.0 s against 10.8 s at n = 60.)
"""

from __future__ import annotations

from typing import Literal

from maneuver.budget import Deadline
from maneuver.plugins.backends.temporal import sat
from maneuver.plugins.backends.temporal.leaves import PreparedDTN
from maneuver.plugins.backends.temporal.milp import solve_dtn_milp
from maneuver.plugins.backends.temporal.model import DTN, DTNSolution

Method = Literal["stn", "milp", "sat", "auto"]
METHODS: tuple[str, ...] = ("stn", "milp", "sat", "auto")


def solve_stn_network(dtn: DTN, deadline: Deadline | None = None) -> DTNSolution:
    """Solve a DTN without real disjunctions as an STN, exactly.

    Raises ``ValueError`` when some disjunction has two satisfiable disjuncts or more.
    """
    deadline = deadline or Deadline()
    stats: dict[str, object] = {"method": "stn", "stn_checks": 0}
    prepared = PreparedDTN.of(dtn)
    if prepared.open_disjunctions:
        raise ValueError(
            f"method 'stn' needs a DTN without real disjunctions; this one has "
            f"{prepared.open_disjunctions} (use 'milp', 'sat' or 'auto')")
    if deadline.expired():
        return DTNSolution(None, stats=stats)
    if prepared.empty is not None:
        stats["empty_disjunction"] = prepared.empty
        return DTNSolution(False, stats=stats)
    members = [group[0][0] for group in prepared.groups]
    stats["stn_checks"] = 1
    potential, cycle = prepared.pool.check(members)
    if potential is None:
        assert cycle is not None
        stats["negative_cycle"] = [prepared.disjunction_of[_group_of(prepared, p)]
                                   for p in cycle]
        return DTNSolution(False, stats=stats)
    return prepared.finish(members, potential, stats)


def _group_of(prepared: PreparedDTN, pool_index: int) -> int:
    """The group holding pool difference ``pool_index`` (one per group in an STN)."""
    for group_index, group in enumerate(prepared.groups):
        if any(p == pool_index for p, _ in group):
            return group_index
    raise KeyError(pool_index)


def solve_dtn(dtn: DTN, deadline: Deadline | None = None, method: Method = "auto") -> DTNSolution:
    """Solve ``dtn`` under ``deadline`` with ``method`` (``"stn"``, ``"milp"``,
    ``"sat"`` or ``"auto"``); ``feasible`` is ``None`` when the deadline expires."""
    if method == "stn":
        return solve_stn_network(dtn, deadline)
    if method == "milp":
        return solve_dtn_milp(dtn, deadline)
    if method == "sat":
        return sat.solve_dtn_sat(dtn, deadline)
    if method == "auto":
        if all(len(group) <= 1 for group in dtn.disjunctions):
            return solve_stn_network(dtn, deadline)
        if sat.available():
            return sat.solve_dtn_sat(dtn, deadline)
        return solve_dtn_milp(dtn, deadline)
    raise ValueError(f"unknown method {method!r}; known: {', '.join(METHODS)}")
