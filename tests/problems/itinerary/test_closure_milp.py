"""The closure MILP against brute force and a Held-Karp reference (thesis §3.3.4), on the
HiGHS backend, on cvxpy, and on a backend without LP duals."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from maneuver.budget import Budget
from maneuver.plugins.backends.highs import HighsBackend, HighsModel
from maneuver.plugins.backends.milp import MILP, MilpSolution
from maneuver.problems.itinerary.paths.terminals import OrderSolution, check_order, order_cost
from maneuver.problems.itinerary.solvers.brute_force import brute_force_order
from maneuver.problems.itinerary.solvers.closure_milp import solve_closure_milp
from maneuver.testing import needs_extra

HIGHS = HighsBackend()


def _held_karp(costs: np.ndarray) -> float:
    """Reference DP over subsets of 1..k (start 0, end k + 1)."""
    k = costs.shape[0] - 2
    if k == 0:
        return float(costs[0, 1])
    best = {(1 << (j - 1), j): costs[0, j] for j in range(1, k + 1)}
    for size in range(2, k + 1):
        for subset in itertools.combinations(range(1, k + 1), size):
            mask = sum(1 << (j - 1) for j in subset)
            for j in subset:
                rest = mask ^ (1 << (j - 1))
                best[(mask, j)] = min(best[(rest, i)] + costs[i, j] for i in subset if i != j)
    full = (1 << k) - 1
    return float(min(best[(full, j)] + costs[j, k + 1] for j in range(1, k + 1)))


def _instance(rng: np.random.Generator, kind: str, k: int) -> np.ndarray:
    size = k + 2
    if kind == "metric":
        points = rng.random((size, 2))
        return np.linalg.norm(points[:, None] - points[None], axis=2)
    if kind == "asymmetric":
        costs = rng.integers(1, 30, (size, size)).astype(float)
    elif kind == "zeros":
        costs = rng.integers(0, 3, (size, size)).astype(float)
        costs = np.minimum(costs, costs.T)
    else:  # round trip: start == dest
        points = rng.random((size - 1, 2))
        points = np.vstack([points, points[:1]])
        return np.linalg.norm(points[:, None] - points[None], axis=2)
    np.fill_diagonal(costs, 0.0)
    return costs


def _check(costs: np.ndarray, solution: OrderSolution, expected: float) -> None:
    check_order(costs, solution.order)
    assert solution.proven_optimal
    assert solution.cost == pytest.approx(expected, abs=1e-6)
    assert order_cost(costs, solution.order) == pytest.approx(solution.cost)
    assert solution.bound == pytest.approx(expected, abs=1e-6)
    for counter in ("lp_solves", "mip_solves", "cuts", "rounds", "fixed_by_reduced_cost"):
        assert counter in solution.stats


@pytest.mark.parametrize("kind", ["metric", "asymmetric", "zeros", "round_trip"])
def test_equals_brute_force(kind: str) -> None:
    rng = np.random.default_rng(["metric", "asymmetric", "zeros", "round_trip"].index(kind))
    for trial in range(50):
        k = trial % 8
        costs = _instance(rng, kind, k)
        solution = solve_closure_milp(costs, Budget(20).start(), HIGHS)
        _check(costs, solution, brute_force_order(costs).cost)


@pytest.mark.parametrize("kind", ["metric", "asymmetric", "round_trip"])
def test_equals_held_karp_up_to_twelve(kind: str) -> None:
    rng = np.random.default_rng(7)
    for k in (8, 10, 11, 12, 12, 12, 12, 12, 12, 12):
        costs = _instance(rng, kind, k)
        solution = solve_closure_milp(costs, Budget(20).start(), HIGHS)
        _check(costs, solution, _held_karp(costs))


def test_forced_formulations_agree() -> None:
    rng = np.random.default_rng(11)
    for _ in range(10):
        costs = _instance(rng, "metric", 7)
        symmetric = solve_closure_milp(costs, Budget(20).start(), HIGHS, symmetric=True)
        asymmetric = solve_closure_milp(costs, Budget(20).start(), HIGHS, symmetric=False)
        assert symmetric.cost == pytest.approx(asymmetric.cost)


@pytest.mark.parametrize("k", [0, 1, 2])
def test_tiny_instances(k: int) -> None:
    costs = _instance(np.random.default_rng(k), "asymmetric", k)
    solution = solve_closure_milp(costs, Budget(5).start(), HIGHS)
    _check(costs, solution, brute_force_order(costs).cost)


def test_initial_solution_is_used_and_kept() -> None:
    costs = _instance(np.random.default_rng(5), "metric", 7)
    optimum = brute_force_order(costs)
    solution = solve_closure_milp(costs, Budget(20).start(), HIGHS, initial=optimum)
    assert solution.cost == pytest.approx(optimum.cost)


def test_tiny_time_limit_returns_unproven_order() -> None:
    rng = np.random.default_rng(3)
    points = rng.random((62, 2))
    costs = np.linalg.norm(points[:, None] - points[None], axis=2)
    solution = solve_closure_milp(costs, Budget(1e-4).start(), HIGHS)
    check_order(costs, solution.order)
    assert not solution.proven_optimal
    assert solution.bound <= solution.cost + 1e-9


def test_cost_granularity_finds_the_decimal_grid():
    from maneuver.problems.itinerary.solvers.closure_milp import cost_granularity

    assert cost_granularity(np.array([3.0, 7.0, 120.0])) == 1.0
    sums = np.array([40.3 + 133.6, 91.3 + 61.2 + 0.1, 26.9])  # float sums of 1-decimal weights
    assert cost_granularity(sums) == pytest.approx(0.1)
    assert cost_granularity(np.array([0.25, 1.5])) == pytest.approx(0.01)
    assert cost_granularity(np.array([1 / 3, 2.0])) == 0.0


class _NoDualsModel(HighsModel):
    """HiGHS without its LP duals: what a backend offering only ``milp`` returns."""

    def solve(self, *args, **kwargs) -> MilpSolution:
        solution = super().solve(*args, **kwargs)
        solution.reduced_costs = solution.row_duals = None
        return solution


class _NoDualsBackend:
    name = "no_duals"
    capabilities = (MILP,)

    def new_model(self) -> _NoDualsModel:
        return _NoDualsModel()


def test_exact_without_lp_duals_only_without_fixing() -> None:
    rng = np.random.default_rng(21)
    for kind in ("metric", "asymmetric", "round_trip"):
        for k in (3, 6, 8):
            costs = _instance(rng, kind, k)
            solution = solve_closure_milp(costs, Budget(20).start(), _NoDualsBackend())
            _check(costs, solution, brute_force_order(costs).cost)
            assert solution.stats["fixed_by_reduced_cost"] == 0


def test_cvxpy_backend_equals_brute_force() -> None:
    needs_extra("cvxpy", "cvxpy")
    from maneuver.plugins.backends.cvxpy_backend import CvxpyBackend

    backend = CvxpyBackend()
    rng = np.random.default_rng(17)
    fixed = 0
    for kind in ("metric", "asymmetric", "zeros", "round_trip"):
        for k in (2, 5, 8):
            costs = _instance(rng, kind, k)
            solution = solve_closure_milp(costs, Budget(20).start(), backend)
            _check(costs, solution, brute_force_order(costs).cost)
            fixed += solution.stats["fixed_by_reduced_cost"]
    assert fixed > 0  # its reduced costs are used
