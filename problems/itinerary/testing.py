"""Conformance helpers for the itinerary problem, shared by its tests and by plugin authors.

Random terminal cost matrices of every kind a solver must handle, the all-pairs
closure of a weight matrix, and the brute-force optimum of a sub-problem, against
which every bound is checked (``maneuver.testing.assert_bound_admissible``).
"""

from __future__ import annotations

import numpy as np

from maneuver.problems.itinerary.solvers.brute_force import brute_force_order

#: Kinds of terminal matrices: metric closures (undirected, directed, round trip),
#: arbitrary asymmetric, with many zero costs, and symmetric but not metric.
COST_KINDS = ("metric", "directed_metric", "start_is_dest", "asymmetric", "zeros",
              "nonmetric_symmetric")


def closure(weights: np.ndarray) -> np.ndarray:
    """All-pairs shortest paths of a dense weight matrix (``inf`` = no arc; zeros are arcs)."""
    dist = np.array(weights, dtype=float)
    np.fill_diagonal(dist, 0.0)
    for middle in range(dist.shape[0]):
        dist = np.minimum(dist, dist[:, middle, None] + dist[None, middle, :])
    return dist


def random_terminal_costs(rng: np.random.Generator, k: int, kind: str) -> np.ndarray:
    """A ``(k + 2) x (k + 2)`` terminal matrix of ``kind`` (see :data:`COST_KINDS`)."""
    if kind not in COST_KINDS:
        raise ValueError(f"unknown kind {kind!r}; known: {COST_KINDS}")
    size = k + 2
    if kind in ("metric", "directed_metric", "start_is_dest"):
        n = size + int(rng.integers(0, 6))
        weights = np.where(rng.random((n, n)) < 0.4, rng.integers(0, 30, (n, n)), np.inf)
        ring = rng.permutation(n)
        weights[ring, np.roll(ring, 1)] = rng.integers(1, 30, n)
        if kind != "directed_metric":
            weights = np.minimum(weights, weights.T)
        dist = closure(weights)
        nodes = rng.choice(n, size, replace=False)
        if kind == "start_is_dest":
            nodes[-1] = nodes[0]
        return dist[np.ix_(nodes, nodes)]
    costs = rng.random((size, size)) * 10.0
    if kind == "zeros":
        costs = np.where(rng.random((size, size)) < 0.4, 0.0, np.round(costs))
    if kind == "nonmetric_symmetric":
        costs = np.minimum(costs, costs.T)
    np.fill_diagonal(costs, 0.0)
    return costs


def sub_problem_optimum(costs: np.ndarray, current: int, remaining: np.ndarray) -> float:
    """Optimum from terminal ``current`` through ``remaining`` to the destination (brute force)."""
    dest = costs.shape[0] - 1
    terminals = np.concatenate(([current], np.asarray(remaining), [dest])).astype(int)
    return brute_force_order(costs[np.ix_(terminals, terminals)]).cost
