"""Forward A* on the planning domain (thesis §3.3.3, Table 3.4) is optimal and walks the graph."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from maneuver.budget import Budget
from maneuver.problems.itinerary.solvers.astar import AStarOutcome, astar_planning_domain
from maneuver.problems.itinerary.solvers.brute_force import brute_force_order
from maneuver.problems.itinerary.testing import closure


def random_graph(rng: np.random.Generator, n: int, directed: bool,
                 density: float = 0.25) -> np.ndarray:
    """Weight matrix (``inf`` = no arc), strongly connected through a random ring."""
    weights = np.where(rng.random((n, n)) < density,
                       rng.integers(0, 20, (n, n)).astype(float), np.inf)
    ring = rng.permutation(n)
    weights[ring, np.roll(ring, 1)] = rng.integers(1, 20, n)
    if not directed:
        weights = np.minimum(weights, weights.T)
    np.fill_diagonal(weights, np.inf)
    return weights


def out_arcs(weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CSR out-arcs of a weight matrix."""
    heads = [np.flatnonzero(np.isfinite(row)) for row in weights]
    indptr = np.concatenate(([0], np.cumsum([h.size for h in heads])))
    indices = np.concatenate(heads)
    arc_weights = np.concatenate([row[h] for row, h in zip(weights, heads, strict=True)])
    return indptr, indices, arc_weights



def solve(weights: np.ndarray, start: int, dest: int, mandatory: np.ndarray,
          budget: Budget | None = None, heuristic: str = "mst") -> AStarOutcome:
    indptr, indices, arc_weights = out_arcs(weights)
    return astar_planning_domain(indptr, indices, arc_weights, closure(weights), start, dest,
                                 mandatory, (budget or Budget()).start(), heuristic=heuristic)


def closure_optimum(weights: np.ndarray, start: int, dest: int, mandatory: np.ndarray) -> float:
    terminals = np.concatenate(([start], mandatory, [dest])).astype(int)
    dist = closure(weights)
    return brute_force_order(dist[np.ix_(terminals, terminals)]).cost


def assert_valid_walk(weights: np.ndarray, outcome: AStarOutcome, start: int, dest: int,
                      mandatory: np.ndarray) -> None:
    path = outcome.path
    assert path[0] == start and path[-1] == dest
    assert set(mandatory.tolist()) <= set(path)
    arcs = [weights[u, v] for u, v in itertools.pairwise(path)]
    assert all(np.isfinite(arcs)), "the path uses a missing arc"
    assert outcome.cost == pytest.approx(sum(arcs), abs=1e-9)


def random_instance(rng: np.random.Generator, n: int, k: int,
                    same_ends: bool = False) -> tuple[int, int, np.ndarray]:
    nodes = rng.choice(n, k + 2, replace=False)
    start = int(nodes[0])
    dest = start if same_ends else int(nodes[-1])
    return start, dest, nodes[1:-1]


@pytest.mark.parametrize("directed", (False, True))
def test_astar_equals_brute_force_on_the_closure(directed: bool) -> None:
    rng = np.random.default_rng(40 + directed)
    for index in range(60):
        n = int(rng.integers(6, 16))
        k = int(rng.integers(0, min(7, n - 2) + 1))
        weights = random_graph(rng, n, directed)
        start, dest, mandatory = random_instance(rng, n, k, same_ends=index % 5 == 0)
        outcome = solve(weights, start, dest, mandatory)
        assert outcome.proven_optimal
        optimum = closure_optimum(weights, start, dest, mandatory)
        assert outcome.cost == pytest.approx(optimum, abs=1e-9)
        assert outcome.bound == pytest.approx(optimum, abs=1e-9)
        assert_valid_walk(weights, outcome, start, dest, mandatory)


def test_zero_heuristic_agrees_and_expands_more() -> None:
    rng = np.random.default_rng(3)
    more = 0
    for _ in range(15):
        weights = random_graph(rng, 14, directed=bool(rng.integers(2)))
        start, dest, mandatory = random_instance(rng, 14, 5)
        informed = solve(weights, start, dest, mandatory)
        blind = solve(weights, start, dest, mandatory, heuristic="zero")
        assert blind.cost == pytest.approx(informed.cost, abs=1e-9)
        assert_valid_walk(weights, blind, start, dest, mandatory)
        more += blind.stats["states_expanded"] >= informed.stats["states_expanded"]
    assert more == 15


def test_start_equal_to_dest_without_mandatory_nodes_is_the_empty_walk() -> None:
    weights = random_graph(np.random.default_rng(0), 6, directed=True)
    outcome = solve(weights, 2, 2, np.array([], dtype=int))
    assert outcome.path == [2] and outcome.cost == 0.0 and outcome.proven_optimal


def test_unreachable_dest_is_reported() -> None:
    weights = np.full((3, 3), np.inf)
    weights[0, 1] = 1.0
    outcome = solve(weights, 0, 2, np.array([1]))
    assert outcome.path == [] and outcome.cost == np.inf and outcome.proven_optimal


def test_budget_exhaustion_returns_an_unproven_valid_walk() -> None:
    rng = np.random.default_rng(17)
    weights = random_graph(rng, 40, directed=True, density=0.15)
    start, dest, mandatory = random_instance(rng, 40, 12)
    exact = solve(weights, start, dest, mandatory)
    for budget in (Budget(node_limit=1), Budget(time_limit=1e-9)):
        outcome = solve(weights, start, dest, mandatory, budget=budget, heuristic="zero")
        assert not outcome.proven_optimal
        assert_valid_walk(weights, outcome, start, dest, mandatory)
        assert outcome.bound <= exact.cost + 1e-9
        assert outcome.cost >= exact.cost - 1e-9


def test_unknown_heuristic_is_refused() -> None:
    weights = random_graph(np.random.default_rng(0), 4, directed=False)
    with pytest.raises(ValueError, match="known"):
        solve(weights, 0, 1, np.array([2]), heuristic="magic")


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(4, 12), st.booleans())
def test_astar_is_optimal_on_random_graphs(seed: int, n: int, directed: bool) -> None:
    rng = np.random.default_rng(seed)
    weights = random_graph(rng, n, directed, density=0.3)
    k = int(rng.integers(0, min(6, n - 2) + 1))
    start, dest, mandatory = random_instance(rng, n, k, same_ends=bool(rng.integers(2)))
    outcome = solve(weights, start, dest, mandatory)
    assert outcome.cost == pytest.approx(closure_optimum(weights, start, dest, mandatory),
                                         abs=1e-9)
    assert_valid_walk(weights, outcome, start, dest, mandatory)
