"""The terminal cost matrix every order-based solver works on (thesis §3.3.4).

Solving ``(start, dest, M)`` reduces to ordering ``M``: the walk is the
concatenation of shortest paths ``start -> m_1 -> ... -> m_k -> dest``.  Solvers
that search orders see only the ``(k + 2) x (k + 2)`` matrix ``C`` of shortest-path
costs between *terminals*: index ``0`` is the start, ``1..k`` the mandatory nodes,
``k + 1`` the destination.  ``C`` may be asymmetric (directed graphs) and may hold
``inf`` only when the instance is infeasible, which is checked before any solver.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class OrderSolution:
    """An order of the mandatory terminals and what the solver proved about it.

    ``order`` lists terminal indices in ``1..k`` (each once); ``bound`` is a proven
    lower bound on the optimum (equal to ``cost`` when ``proven_optimal``).
    ``stats`` holds counters such as ``nodes``, ``states``, ``backtracks``,
    ``lp_solves``, ``cuts``.
    """

    order: tuple[int, ...]
    cost: float
    proven_optimal: bool
    bound: float
    stats: dict[str, Any] = field(default_factory=dict)


def order_cost(costs: np.ndarray, order: Sequence[int]) -> float:
    """Cost of visiting ``order`` from terminal 0 to terminal ``k + 1``."""
    dest = costs.shape[0] - 1
    sequence = [0, *order, dest]
    return float(costs[sequence[:-1], sequence[1:]].sum())


def check_order(costs: np.ndarray, order: Sequence[int]) -> None:
    """Raise ``ValueError`` unless ``order`` is a permutation of ``1..k``."""
    k = costs.shape[0] - 2
    if sorted(order) != list(range(1, k + 1)):
        raise ValueError(f"order {list(order)} is not a permutation of 1..{k}")
