"""The Held-Karp path bound never exceeds the optimum and reaches it when the best
penalised tree is a path (§3.3.4 terminal matrix, §4.3 subtour LP)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from maneuver.budget import Budget
from maneuver.problems.itinerary.components import local_solver
from maneuver.problems.itinerary.paths.prepared import PreparedMission
from maneuver.problems.itinerary.paths.terminals import OrderSolution, order_cost
from maneuver.problems.itinerary.solvers.bounds import (
    instant_lower_bound,
    minimum_spanning_tree_weight,
)
from maneuver.problems.itinerary.solvers.path_lagrangian import (
    path_held_karp_bound,
    penalised_tree,
)
from maneuver.problems.itinerary.testing import COST_KINDS, brute_force_order, random_terminal_costs


@pytest.mark.parametrize("kind", COST_KINDS)
def test_the_bound_never_exceeds_the_brute_force_optimum(kind: str) -> None:
    rng = np.random.default_rng(11)
    for _ in range(12):
        k = int(rng.integers(1, 7))
        costs = random_terminal_costs(rng, k, kind)
        best = brute_force_order(costs)
        found = path_held_karp_bound(costs, best.cost, Budget(time_limit=5).start(),
                                     max_steps=300)
        assert found.bound <= best.cost + 1e-9 * max(1.0, abs(best.cost))
        if found.proven:
            assert found.bound == pytest.approx(best.cost)


def test_the_ascent_beats_the_instant_bound_on_points_in_the_plane() -> None:
    """Euclidean terminals: the ascent climbs far above zeta and the spanning tree,
    to within a few percent of the optimum (the subtour LP is usually within 1%)."""
    rng = np.random.default_rng(2)
    points = rng.uniform(0, 100, (9, 2))
    costs = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    best = brute_force_order(costs)
    found = path_held_karp_bound(costs, best.cost, Budget(time_limit=5).start())
    assert instant_lower_bound(costs) < found.bound <= best.cost + 1e-9
    assert found.bound >= 0.95 * best.cost
    assert found.stats["steps"] > 1


def test_a_line_is_proven_at_once() -> None:
    """Terminals on a line in order: the spanning tree is the path, gradient zero."""
    positions = np.array([0.0, 1.0, 3.0, 6.0, 10.0])
    costs = np.abs(positions[:, None] - positions[None, :])
    found = path_held_karp_bound(costs, 10.0, Budget(time_limit=5).start())
    assert found.proven and found.bound == pytest.approx(10.0)
    assert found.stats["steps"] == 1


def test_penalised_tree_matches_the_spanning_tree_weight() -> None:
    rng = np.random.default_rng(4)
    raw = rng.uniform(0, 10, (12, 12))
    weights = np.minimum(raw, raw.T)
    np.fill_diagonal(weights, 0.0)
    penalties = rng.uniform(-2, 2, 12)
    total, degrees = penalised_tree(weights, penalties)
    penalised = weights + penalties[:, None] + penalties[None, :]
    plain, plain_degrees = penalised_tree(penalised, np.zeros(12))
    assert total == pytest.approx(plain)
    assert degrees.sum() == 2 * 11 and np.array_equal(degrees, plain_degrees)
    # against the spanning-tree bound's own Prim (bounds.py), written apart
    assert total == pytest.approx(minimum_spanning_tree_weight(penalised))


def test_an_infinite_entry_gives_no_bound() -> None:
    costs = np.array([[0.0, math.inf, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 0.0]])
    assert path_held_karp_bound(costs, 3.0, Budget(time_limit=1).start()).bound == -math.inf


class _Context:
    def __init__(self, seconds: float) -> None:
        self.deadline = Budget(time_limit=seconds).start()

    def report_incumbent(self, cost: float, source: str) -> None:
        pass


def test_certified_order_bounds_large_missions_by_the_ascent(monkeypatch) -> None:
    """From LAGRANGIAN_FROM terminals on, the certified bound is the ascent's: a valid
    bound (at most the optimum) above the instant bound."""
    monkeypatch.setattr(local_solver, "LAGRANGIAN_FROM", 5)
    rng = np.random.default_rng(6)
    points = rng.uniform(0, 100, (9, 2))
    costs = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    best = brute_force_order(costs)
    order = tuple(range(1, 8))
    start = OrderSolution(order, order_cost(costs, order), False, -math.inf, {})
    stats: dict = {}
    certified = local_solver.certified_order(PreparedMission.of_terminal_costs(costs), start,
                                             _Context(2.0), None, stats, prove=False)
    assert "lagrangian_stats" in stats and "bound_stats" not in stats
    assert instant_lower_bound(costs) < certified.bound <= best.cost + 1e-9
