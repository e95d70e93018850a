"""Exhaustive enumeration of visit orders: the reference every exact solver meets.

It prices all ``k!`` orders of the mandatory search tree's leaves at once with
numpy (thesis §3.3.4) and is only meant for tests and tiny instances.
"""

from __future__ import annotations

from itertools import permutations

import numpy as np

from maneuver.problems.itinerary.paths.terminals import OrderSolution

__all__ = ["MAX_BRUTE_FORCE_TERMINALS", "brute_force_order"]

#: 9! = 362,880 orders is the most we enumerate.
MAX_BRUTE_FORCE_TERMINALS = 9


def brute_force_order(costs: np.ndarray) -> OrderSolution:
    """The cheapest order among all permutations of ``1..k`` (refuses ``k > 9``)."""
    k = costs.shape[0] - 2
    if k > MAX_BRUTE_FORCE_TERMINALS:
        raise ValueError(
            f"brute force enumerates k! orders; k = {k} exceeds {MAX_BRUTE_FORCE_TERMINALS}"
        )
    if k == 0:
        cost = float(costs[0, 1])
        return OrderSolution((), cost, True, cost, {"orders": 1})
    orders = np.array(list(permutations(range(1, k + 1))), dtype=np.intp)
    count = orders.shape[0]
    sequences = np.hstack((np.zeros((count, 1), np.intp), orders,
                           np.full((count, 1), k + 1, np.intp)))
    totals = costs[sequences[:, :-1], sequences[:, 1:]].sum(axis=1)
    best = int(np.argmin(totals))
    cost = float(totals[best])
    return OrderSolution(tuple(int(t) for t in orders[best]), cost, True, cost,
                         {"orders": count})
