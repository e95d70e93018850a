"""The vectorized per-set bounds of the B&B (``solvers/node_bounds.py``) against the
scalar bounds of ``solvers/bounds.py``, for every ``(last, remaining set)``.

A weaker vector (``zeta - 1`` is still admissible) passed every test before: only
wrong optima were caught.  Here the vector must equal the scalar bound."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from maneuver.problems.itinerary.solvers.bounds import mst_remaining, zeta_remaining
from maneuver.problems.itinerary.solvers.node_bounds import (
    MinimumSpanningTreeNodeBound,
    ZetaNodeBound,
)


def random_costs(k: int, seed: int, symmetric: bool, with_inf: bool = False) -> np.ndarray:
    rng = np.random.default_rng(seed)
    costs = rng.integers(0, 60, (k + 2, k + 2)).astype(float)
    if symmetric:
        costs = np.minimum(costs, costs.T)
    if with_inf:  # a directed closure: some pairs cannot reach each other
        costs[rng.random(costs.shape) < 0.2] = np.inf
    np.fill_diagonal(costs, 0.0)
    return costs


def every_node(k: int):
    """Every tree node ``(last, visited)`` with ``last`` a mandatory terminal in
    ``visited``, and the start."""
    yield 0, 0
    for size in range(1, k + 1):
        for chosen in itertools.combinations(range(1, k + 1), size):
            visited = sum(1 << (t - 1) for t in chosen)
            for last in chosen:
                yield last, visited


CASES = [(k, seed, symmetric, with_inf) for k in (1, 2, 3, 5, 7) for seed in range(3)
         for symmetric in (True, False) for with_inf in (False, True)]


@pytest.mark.parametrize(("vector", "scalar"), [(ZetaNodeBound, zeta_remaining),
                                              (MinimumSpanningTreeNodeBound, mst_remaining)],
                         ids=["zeta", "mst"])
@pytest.mark.parametrize(("k", "seed", "symmetric", "with_inf"), CASES)
def test_vector_bound_equals_scalar_bound(vector, scalar, k, seed, symmetric, with_inf):
    costs = random_costs(k, seed, symmetric, with_inf)
    bound = vector(costs)
    for last, visited in every_node(k):
        remaining = np.array([t for t in range(1, k + 1) if not visited >> (t - 1) & 1],
                             dtype=np.intp)
        expected = scalar(costs, last, remaining)
        got = bound.remaining((last, visited, 0.0, None))
        if np.isinf(expected):
            assert got == expected, (last, visited)
        else:
            assert got == pytest.approx(expected, abs=1e-9, rel=0), (last, visited)
