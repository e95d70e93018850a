"""The flow model of thesis §3.2.1.2: the exact "connected" form and the literal one."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from maneuver.budget import Budget
from maneuver.plugins.backends.highs import HighsBackend
from maneuver.problems.itinerary.solvers.closure_milp import solve_closure_milp
from maneuver.problems.itinerary.solvers.flow import solve_flow_model
from maneuver.testing import needs_extra

HIGHS = HighsBackend()


def _cvxpy_backend():
    needs_extra("cvxpy", "cvxpy")
    from maneuver.plugins.backends.cvxpy_backend import CvxpyBackend

    return CvxpyBackend()


def _random_graph(rng: np.random.Generator, n: int, directed: bool):
    """A strongly connected random graph as arc arrays (both directions if undirected)."""
    while True:
        adjacency = (rng.random((n, n)) < 0.35) & ~np.eye(n, dtype=bool)
        weights = rng.integers(1, 10, (n, n)).astype(float)
        if not directed:
            adjacency = np.triu(adjacency, 1)
            adjacency = adjacency | adjacency.T
            weights = np.triu(weights, 1) + np.triu(weights, 1).T
        tails, heads = np.nonzero(adjacency)
        arc_weights = weights[tails, heads]
        graph = csr_matrix((arc_weights, (tails, heads)), shape=(n, n))
        distances = shortest_path(graph, directed=True)
        if np.isfinite(distances).all():
            return tails, heads, arc_weights, distances


def _check_walk(path, tails, heads, weights, start, dest, mandatory, cost) -> None:
    arcs = {}
    for t, h, w in zip(tails, heads, weights, strict=True):
        arcs[(int(t), int(h))] = min(arcs.get((int(t), int(h)), np.inf), float(w))
    assert path[0] == start and path[-1] == dest
    assert set(int(m) for m in mandatory) <= set(path)
    steps = list(itertools.pairwise(path))
    assert all(step in arcs for step in steps)
    assert sum(arcs[step] for step in steps) == pytest.approx(cost)


@pytest.mark.parametrize("directed", [False, True])
def test_connected_equals_closure_optimum(directed: bool) -> None:
    rng = np.random.default_rng(int(directed))
    for _ in range(12):
        n = int(rng.integers(5, 11))
        tails, heads, weights, distances = _random_graph(rng, n, directed)
        start, dest = int(rng.integers(n)), int(rng.integers(n))
        others = [v for v in range(n) if v not in (start, dest)]
        mandatory = rng.choice(others, int(rng.integers(0, min(4, len(others)) + 1)), replace=False)
        terminals = [start, *mandatory.tolist(), dest]
        expected = solve_closure_milp(distances[np.ix_(terminals, terminals)], Budget(10).start(),
                                      HIGHS)
        outcome = solve_flow_model(n, tails, heads, weights, start, dest, mandatory,
                                   Budget(10).start(), HIGHS)
        assert outcome.proven_optimal
        assert outcome.cost == pytest.approx(expected.cost)
        assert outcome.bound == pytest.approx(expected.cost)
        _check_walk(outcome.path, tails, heads, weights, start, dest, mandatory, outcome.cost)
        assert {"variables", "constraints", "seconds", "status"} <= set(outcome.stats)
        assert outcome.stats["backend"] == "highs"


@pytest.mark.parametrize("directed", [False, True])
def test_cvxpy_backend_equals_highs(directed: bool) -> None:
    cvxpy_backend = _cvxpy_backend()
    rng = np.random.default_rng(9 + int(directed))
    for _ in range(4):
        n = int(rng.integers(6, 10))
        tails, heads, weights, _ = _random_graph(rng, n, directed)
        mandatory = rng.choice(np.arange(1, n - 1), 3, replace=False)
        native = solve_flow_model(n, tails, heads, weights, 0, n - 1, mandatory,
                                  Budget(10).start(), HIGHS)
        modelled = solve_flow_model(n, tails, heads, weights, 0, n - 1, mandatory,
                                    Budget(10).start(), cvxpy_backend)
        assert native.proven_optimal and modelled.proven_optimal
        assert modelled.cost == pytest.approx(native.cost)
        assert modelled.bound == pytest.approx(native.bound)
        _check_walk(modelled.path, tails, heads, weights, 0, n - 1, mandatory, modelled.cost)
        assert modelled.stats["backend"] == "cvxpy"


def _both_directions(edges):
    tails = np.array([a for a, b, _ in edges] + [b for a, b, _ in edges])
    heads = np.array([b for a, b, _ in edges] + [a for a, b, _ in edges])
    weights = np.array([w for *_, w in edges] * 2, dtype=float)
    return tails, heads, weights


def test_thesis_formulation_cannot_reenter_a_leaf() -> None:
    # path 0 - 1 - 2 with a mandatory leaf 3 hanging off 1: the walk uses 1-3 twice.
    tails, heads, weights = _both_directions([(0, 1, 1), (1, 2, 1), (1, 3, 5)])
    connected = solve_flow_model(4, tails, heads, weights, 0, 2, np.array([3]),
                                 Budget(10).start(), HIGHS)
    assert connected.proven_optimal and connected.cost == pytest.approx(12.0)
    assert connected.path == [0, 1, 3, 1, 2]
    thesis = solve_flow_model(4, tails, heads, weights, 0, 2, np.array([3]), Budget(10).start(),
                              HIGHS, formulation="thesis")
    assert thesis.stats["status"] == "infeasible"
    assert thesis.path is None and not thesis.proven_optimal


def test_thesis_formulation_accepts_a_disconnected_triangle() -> None:
    # start 0 -> dest 1 directly (cost 1); a mandatory triangle 3-4-5 hangs 50 away.
    edges = [(0, 1, 1), (1, 2, 50), (2, 3, 1), (3, 4, 1), (4, 5, 1), (5, 3, 1)]
    tails, heads, weights = _both_directions(edges)
    mandatory = np.array([3, 4, 5])
    connected = solve_flow_model(6, tails, heads, weights, 0, 1, mandatory, Budget(10).start(),
                                 HIGHS)
    assert connected.proven_optimal
    _check_walk(connected.path, tails, heads, weights, 0, 1, mandatory, connected.cost)
    assert connected.cost == pytest.approx(1 + 50 + 1 + 3 + 1 + 50)
    thesis = solve_flow_model(6, tails, heads, weights, 0, 1, mandatory, Budget(10).start(),
                              HIGHS, formulation="thesis")
    assert thesis.stats["model_objective"] == pytest.approx(4.0)  # far too cheap
    assert thesis.stats["model_objective"] < connected.cost
    assert thesis.path is None and not thesis.proven_optimal


def test_start_equals_dest_and_no_mandatory() -> None:
    tails, heads, weights = _both_directions([(0, 1, 2), (1, 2, 3)])
    round_trip = solve_flow_model(3, tails, heads, weights, 0, 0, np.array([2]),
                                  Budget(10).start(), HIGHS)
    assert round_trip.cost == pytest.approx(10.0) and round_trip.path == [0, 1, 2, 1, 0]
    direct = solve_flow_model(3, tails, heads, weights, 0, 2, np.array([], dtype=int),
                              Budget(10).start(), HIGHS)
    assert direct.cost == pytest.approx(5.0) and direct.path == [0, 1, 2]


def test_tiny_time_limit_is_not_proven_and_does_not_raise() -> None:
    rng = np.random.default_rng(4)
    tails, heads, weights, _ = _random_graph(rng, 10, directed=False)
    outcome = solve_flow_model(10, tails, heads, weights, 0, 9, np.arange(1, 9),
                               Budget(1e-9).start(), HIGHS)
    assert not outcome.proven_optimal


def test_unknown_formulation_is_an_error() -> None:
    tails, heads, weights = _both_directions([(0, 1, 1)])
    with pytest.raises(ValueError, match="formulation"):
        solve_flow_model(2, tails, heads, weights, 0, 1, np.array([], dtype=int),
                         Budget(1).start(), HIGHS, formulation="other")  # type: ignore[arg-type]
