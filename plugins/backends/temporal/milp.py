"""DTNs by a big-M MILP on HiGHS, as the thesis solves R-TDC leaves (§6.2.2.1).

One continuous column per timepoint (``x[0]`` fixed to 0), one binary per disjunct
of an open disjunction, ``sum b >= 1`` per disjunction, and per disjunct the rows
``lower - M (1 - b) <= x[later] - x[earlier] <= upper + M (1 - b)`` (a row is
omitted for an infinite bound).  The big-M is safe: with ``S`` the sum of the
absolute finite bounds (scaled to integers), every consistent choice of disjuncts
has a schedule with ``|x| <= 2 S`` (shortest-path values, see :mod:`.stn`), so the
columns are boxed in ``[-H, H]``, ``H = 2 S + 1``, and ``M = 2 H + |bound|`` relaxes
any row.

HiGHS works in floats with tolerances, so the MILP only *chooses* disjuncts; the
choice is re-solved exactly (:func:`~maneuver.plugins.backends.temporal.stn`'s
pool) and its schedule verified on Fractions.  Should the exact check refute a
choice, its negative cycle is added as a no-good row and the MILP re-solved: a
schedule is never returned unverified.  An "infeasible" answer rests on HiGHS'
tolerances (bounds are scaled to integers first to keep the data exact when they
fit in 2^40); ``stats["infeasible_by"]`` says so.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from maneuver.budget import Deadline
from maneuver.plugins.backends.highs import HighsModel, MilpStatus
from maneuver.plugins.backends.temporal.leaves import PreparedDTN, prepare_leaf
from maneuver.plugins.backends.temporal.model import DTN, DTNSolution

EXACT_INTEGER_LIMIT = 2**40
"""Scaled bounds up to this size are handed to HiGHS as integers (exact in a double)."""

MAX_REPAIRS = 1000
"""No-good rounds after numerically refuted choices, before giving up honestly."""


def solve_dtn_milp(dtn: DTN, deadline: Deadline | None = None) -> DTNSolution:
    """Solve ``dtn`` by big-M MILP; ``feasible`` is ``None`` when ``deadline`` expires."""
    deadline = deadline or Deadline()
    stats: dict[str, Any] = {"method": "milp", "milp_solves": 0, "stn_checks": 0,
                             "repairs": 0}
    prepared, potential, settled = prepare_leaf(dtn, stats, deadline)
    if settled is not None:
        return settled
    assert prepared is not None and potential is not None
    pool = prepared.pool

    model, binary_of = _build(prepared)
    while True:
        stats["milp_solves"] += 1
        solution = model.solve(deadline)
        if solution.status is MilpStatus.INFEASIBLE:
            stats["infeasible_by"] = "HiGHS (floating point, integer data)" \
                if _unit(prepared) == 1.0 else "HiGHS (floating point)"
            return DTNSolution(False, stats=stats)
        if not solution.has_solution or solution.status is not MilpStatus.OPTIMAL:
            return DTNSolution(None, stats={**stats, "highs_status": solution.status.value})
        values = solution.values
        assert values is not None
        members = []
        for group in prepared.groups:
            if len(group) == 1:
                members.append(group[0][0])
            else:
                members.append(max((p for p, _ in group), key=lambda p: values[binary_of[p]]))
        stats["stn_checks"] += 1
        found, cycle = pool.check(members, list(potential))
        if found is not None:
            return prepared.finish(members, found, stats)
        assert cycle is not None
        stats["repairs"] += 1
        if stats["repairs"] > MAX_REPAIRS or deadline.expired():
            return DTNSolution(None, stats=stats)
        open_cycle = [p for p in cycle if p in binary_of]
        if not open_cycle:  # the plain constraints alone cannot clash (checked above)
            raise AssertionError("negative cycle among plain constraints after a feasible check")
        columns = [binary_of[p] for p in open_cycle]
        model.add_rows(-np.inf, [len(columns) - 1.0], [0], columns, np.ones(len(columns)))


def _unit(prepared: PreparedDTN) -> float:
    """The factor turning scaled integer bounds into HiGHS data (1 when exact)."""
    largest = max((abs(w) for pair in prepared.pool.edges for _, _, w in pair), default=0)
    return 1.0 if largest <= EXACT_INTEGER_LIMIT else 1.0 / prepared.pool.scale


def _build(prepared: PreparedDTN) -> tuple[HighsModel, dict[int, int]]:
    """The big-M model of ``prepared``; maps pool index -> binary column."""
    pool = prepared.pool
    unit = _unit(prepared)
    total = sum(abs(w) for pair in pool.edges for _, _, w in pair) * unit
    horizon = 2.0 * total + 1.0
    n = pool.n
    model = HighsModel()
    lower = np.full(n, -horizon)
    upper = np.full(n, horizon)
    lower[0] = upper[0] = 0.0
    model.add_variables(n, lower=lower, upper=upper)
    binary_of: dict[int, int] = {}
    open_pool = [p for group in prepared.groups if len(group) > 1 for p, _ in group]
    if open_pool:
        columns = model.add_variables(len(open_pool), lower=0.0, upper=1.0, integer=True)
        binary_of = dict(zip(open_pool, columns.tolist(), strict=True))
    rows: list[tuple[list[int], list[float]]] = []
    row_lower: list[float] = []
    row_upper: list[float] = []
    for group in prepared.groups:
        for p, _ in group:
            d = pool.differences[p]
            scaled = {(tail, head): w * unit for tail, head, w in pool.edges[p]}
            up = scaled.get((d.earlier, d.later))
            low = scaled.get((d.later, d.earlier))
            low = -low if low is not None else None
            if p not in binary_of:
                rows.append(([d.later, d.earlier], [1.0, -1.0]))
                row_lower.append(low if low is not None else -np.inf)
                row_upper.append(up if up is not None else np.inf)
                continue
            b = binary_of[p]
            if up is not None:  # x_l - x_e + M b <= up + M
                big_m = 2.0 * horizon + abs(up)
                rows.append(([d.later, d.earlier, b], [1.0, -1.0, big_m]))
                row_lower.append(-np.inf)
                row_upper.append(up + big_m)
            if low is not None:  # x_l - x_e - M b >= low - M
                big_m = 2.0 * horizon + abs(low)
                rows.append(([d.later, d.earlier, b], [1.0, -1.0, -big_m]))
                row_lower.append(low - big_m)
                row_upper.append(np.inf)
        if len(group) > 1:
            rows.append(([binary_of[p] for p, _ in group], [1.0] * len(group)))
            row_lower.append(1.0)
            row_upper.append(np.inf)
    model.add_rows_from_lists(rows, row_lower, row_upper)
    return model, binary_of
