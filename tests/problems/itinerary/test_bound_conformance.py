"""Conformance: every registered itinerary bound never exceeds the brute-force optimum."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.sparse.csgraph import shortest_path

from maneuver.problems.itinerary.paths.prepared import PreparedMission
from maneuver.problems.itinerary.solvers.brute_force import brute_force_order
from maneuver.protocols import Bound, NodeBound
from maneuver.specs import BoundSpec
from maneuver.testing import assert_bound_admissible


def sub_problem_optimum(costs: np.ndarray, current: int, remaining: np.ndarray) -> float:
    """Optimum from ``current`` through ``remaining`` to the destination, by brute force."""
    dest = costs.shape[0] - 1
    keep = [current, *remaining.tolist(), dest]
    return brute_force_order(costs[np.ix_(keep, keep)]).cost


def cases(seed: int, count: int):
    rng = np.random.default_rng(seed)
    for number in range(count):
        k = int(rng.integers(0, 7))
        size = k + 2
        if number % 3 == 0:  # metric closure of a random directed graph, zeros included
            raw = rng.integers(0, 30, size=(size, size)).astype(float)
            raw[rng.random((size, size)) < 0.3] = 0.0
            costs = shortest_path(raw + 1e-12 * (raw == 0), directed=True)
        elif number % 3 == 1:  # symmetric metric
            points = rng.random((size, 2))
            costs = np.linalg.norm(points[:, None] - points[None], axis=2)
        else:  # arbitrary asymmetric
            costs = rng.integers(0, 50, size=(size, size)).astype(float)
        np.fill_diagonal(costs, 0.0)
        for current, chosen in itertools.islice(_states(size, rng), 6):
            yield (costs, current, chosen), sub_problem_optimum(costs, current, chosen)


def _states(size: int, rng: np.random.Generator):
    """``(current, remaining)`` pairs a search-tree node can stand for: the start only
    at the root (nothing visited), a mandatory terminal with any set left."""
    mandatory = np.arange(1, size - 1)
    while True:
        current = int(rng.integers(0, size - 1))
        if current == 0:
            yield 0, mandatory
            continue
        pool = mandatory[mandatory != current]
        chosen = rng.choice(pool, size=int(rng.integers(0, pool.size + 1)), replace=False) \
            if pool.size else pool
        yield current, np.sort(chosen)


def node_of(costs: np.ndarray, current: int, remaining: np.ndarray) -> tuple:
    """The search-tree node standing on ``current`` with exactly ``remaining`` left."""
    k = costs.shape[0] - 2
    visited = ((1 << k) - 1) & ~sum(1 << (int(t) - 1) for t in remaining)
    if current:
        visited |= 1 << (current - 1)
    return (current, visited, 0.0, None)


def registered_bounds(pm):
    names = pm.registry.names("bound", problem="itinerary")
    assert {"zeta", "mst"} <= set(names)
    for name in names:
        spec = pm.registry.get(BoundSpec, name, problem="itinerary")
        if not spec.uses_model:  # model-guided bounds run this check with their model
            yield name, spec.factory(spec.config())


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_every_registered_bound_is_admissible(pm, seed):
    for name, component in registered_bounds(pm):
        assert isinstance(component, Bound)

        def bound_of(case, component=component):
            costs, current, remaining = case
            node_bound = component.prepare(PreparedMission.of_terminal_costs(costs))
            assert isinstance(node_bound, NodeBound)
            return node_bound.remaining(node_of(costs, current, remaining))

        checked = assert_bound_admissible(bound_of, cases(seed, 60), name=name)
        assert checked >= 300
