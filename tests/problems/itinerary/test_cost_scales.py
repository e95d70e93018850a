"""Every shipped itinerary stack on costs of any scale, and fast-tsp's 16-bit range.

fast-tsp takes distances in ``0..65535`` only: the ``fast_tsp`` improver scales the
terminal matrix into that range, re-prices the tour in the true costs and polishes
it, or hands the instance to the Python local search when the cost ratio is too
large.  Every stack of the registry is run on missions whose edge costs are large
(1e6..1e9), fractional (0.001..0.5) and tiny (around 1e-9): each answer must be a
real walk costing exactly what it claims, and every answer proven optimal must be
the brute-force optimum.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from maneuver.budget import Budget
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.problems.itinerary.paths.prepared import PreparedMission, prepare
from maneuver.problems.itinerary.solvers.brute_force import brute_force_order
from maneuver.problems.itinerary.solvers.tour_matrices import (
    UINT16_LIMIT,
    bounded_tour_matrix,
    cycle_to_path,
    tour_to_path,
)
from maneuver.result import Status
from maneuver.specs import SolverSpec
from maneuver.stack import load_stack, resolve_stack
from maneuver.testing import plugin_host_for_tests, shipped_stacks

HOST = plugin_host_for_tests()
SCALES = ("large", "fractional", "tiny")


def _weights(rng: np.random.Generator, scale: str, count: int) -> list[float]:
    if scale == "large":
        return [float(w) for w in rng.integers(10**6, 10**9, count)]
    if scale == "fractional":
        return [round(float(w), 3) for w in rng.uniform(0.001, 0.5, count)]
    return [float(w) * 1e-9 for w in rng.uniform(1.0, 10.0, count)]


def scaled_mission(scale: str, k: int, seed: int, *, directed: bool = False) -> Mission:
    """A random connected graph whose edge costs are drawn at ``scale``."""
    shape = generators.random_connected_graph(max(12, k + 6), 0.3, seed=seed,
                                              directed=directed)
    rng = np.random.default_rng(seed)
    tails, heads = shape.arc_tails, shape.arc_heads
    pairs = sorted({(int(t), int(h)) if directed else tuple(sorted((int(t), int(h))))
                    for t, h in zip(tails, heads, strict=True)})
    weights = _weights(rng, scale, len(pairs))
    edges = [(f"n{a}", f"n{b}", w) for (a, b), w in zip(pairs, weights, strict=True)]
    graph = Graph.from_edges([f"n{i}" for i in range(shape.n)], edges, directed=directed)
    ids = graph.node_ids
    chosen = rng.choice(np.arange(2, graph.n), size=k, replace=False)
    return Mission.create(graph, ids[0], ids[1], [ids[int(i)] for i in chosen])


def walk_cost(mission: Mission, path: list) -> float:
    """The path re-priced from the graph's arcs (cheapest arc between two nodes);
    fails when two consecutive nodes are not linked."""
    graph = mission.graph
    weights: dict[tuple[int, int], float] = {}
    for t, h, w in zip(graph.arc_tails, graph.arc_heads, graph.arc_weights, strict=True):
        key = (int(t), int(h))
        weights[key] = min(float(w), weights.get(key, math.inf))
    index = graph.index
    return math.fsum(weights[(index[a], index[b])] for a, b in itertools.pairwise(path))


def check_answer(mission: Mission, result, name: str) -> None:
    path = result.solution["path"]
    assert path[0] == mission.start and path[-1] == mission.dest, name
    assert set(mission.mandatory) <= set(path), name
    assert math.isclose(walk_cost(mission, path), result.objective, rel_tol=1e-9,
                        abs_tol=0.0), (name, walk_cost(mission, path), result.objective)
    assert sorted(result.solution["order"], key=str) == sorted(mission.mandatory, key=str)


def _is_exact(name: str) -> bool:
    config = resolve_stack(name, HOST)
    return HOST.registry.get(SolverSpec, config.solver.name, problem="itinerary").exact


@pytest.mark.parametrize("name", shipped_stacks(HOST, "itinerary"))
def test_every_stack_prices_its_walk_exactly_at_every_cost_scale(name):
    """Every shipped stack (none skipped): a valid walk costing what it says, and the
    brute-force optimum whenever it says optimal (always, for an exact stack)."""
    stack = load_stack(name, host=HOST)
    exact = _is_exact(name)
    for scale, directed in itertools.product(SCALES, (False, True)):
        mission = scaled_mission(scale, 7, seed=3 + SCALES.index(scale), directed=directed)
        optimum = brute_force_order(prepare(mission).costs).cost
        result = stack.solve(mission, Budget(time_limit=60 if exact else 0.4))
        context = (name, scale, directed, result.message)
        assert result.status in (Status.OPTIMAL, Status.FEASIBLE), context
        check_answer(mission, result, name)
        assert result.objective >= optimum * (1 - 1e-9), context
        if exact:
            assert result.status is Status.OPTIMAL, context
        if result.status is Status.OPTIMAL:
            assert math.isclose(result.objective, optimum, rel_tol=1e-9), context


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("name", ["itinerary/local-fast", "itinerary/local-fast-prove"])
def test_fast_tsp_stacks_run_past_twenty_terminals_at_every_scale(name, scale):
    """The crash: 24 terminals of large costs gave fast-tsp distances above 65535.
    Now fast-tsp runs on the scaled matrix or the stats say why it did not."""
    stack = load_stack(name, host=HOST)
    mission = scaled_mission(scale, 24, seed=11)
    result = stack.solve(mission, Budget(time_limit=1.0))
    assert result.status in (Status.OPTIMAL, Status.FEASIBLE), result.message
    check_answer(mission, result, name)
    stats = result.stats["fast_tsp_stats"]
    assert stats["engine"] in ("fast_tsp", "local_search")
    if stats["engine"] == "local_search":
        assert "cost ratio" in stats["fallback_reason"]


def test_bounded_tour_matrix_fits_16_bits_and_forces_the_free_edge():
    """Brute force over every tour of 8 nodes: on metric costs of any magnitude the
    cheapest tour of the scaled matrix uses the free edge, and opened there it is a
    cheapest path within the rounding."""
    rng = np.random.default_rng(5)
    for magnitude in (1e9, 0.5, 1e-9):
        points = rng.uniform(0.0, 1.0, (8, 2))
        costs = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
        costs *= magnitude
        bounded = bounded_tour_matrix(costs)
        assert bounded.matrix is not None, bounded.reason
        matrix = bounded.matrix
        assert int(matrix.min()) >= 0 and int(matrix.max()) <= UINT16_LIMIT
        assert np.array_equal(matrix, matrix.T)
        tours = [[0, *rest] for rest in itertools.permutations(range(1, 8))]
        tour_costs = [sum(int(matrix[a, b]) for a, b in itertools.pairwise([*t, 0]))
                      for t in tours]
        best = tours[int(np.argmin(tour_costs))]
        path = tour_to_path(best, 7)
        best_path = min(sum(costs[a, b] for a, b in itertools.pairwise((0, *rest, 7)))
                        for rest in itertools.permutations(range(1, 7)))
        found = sum(costs[a, b] for a, b in itertools.pairwise(path))
        assert found <= best_path + 8 / bounded.scale


def test_bounded_tour_matrix_refuses_a_cost_ratio_too_large_for_16_bits():
    costs = np.full((30, 30), 1.3)
    costs[1, 2] = costs[2, 1] = 1e9
    costs[0, 5] = costs[5, 0] = 0.7  # no common grid small enough to be exact
    np.fill_diagonal(costs, 0.0)
    bounded = bounded_tour_matrix(costs)
    assert bounded.matrix is None and "cost ratio" in bounded.reason
    asymmetric = np.arange(16.0).reshape(4, 4)
    assert "asymmetric" in bounded_tour_matrix(asymmetric).reason


def test_a_cheap_outlier_cost_does_not_refuse_the_matrix():
    """One cost a billionth of the others rounds to 0 units: harmless, the tour is
    re-priced in the true costs; only the typical edge must be resolved."""
    costs = np.full((30, 30), 1e9) + np.arange(30.0)[:, None] + np.arange(30.0)
    costs[1, 2] = costs[2, 1] = 1.0
    np.fill_diagonal(costs, 0.0)
    bounded = bounded_tour_matrix(costs)
    assert bounded.matrix is not None, bounded.reason
    assert int(bounded.matrix.max()) <= UINT16_LIMIT


def test_the_forcing_constant_is_one_cost_not_a_path():
    """On a metric matrix the constant need only exceed d(start, dest): the costs
    keep most of the 16 bits even when a path is thousands of edges long."""
    rng = np.random.default_rng(3)
    points = rng.uniform(0, 1000, (400, 2))
    costs = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    bounded = bounded_tour_matrix(costs)
    assert bounded.matrix is not None, bounded.reason
    assert bounded.scale * (costs.max() + costs[0, -1]) == pytest.approx(
        UINT16_LIMIT - 402)


def test_cycle_to_path_opens_any_tour_into_a_path_from_start_to_dest():
    rng = np.random.default_rng(8)
    points = rng.uniform(0, 10, (9, 2))
    costs = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    for _ in range(50):
        tour = [0, *rng.permutation(np.arange(1, 9)).tolist()]
        path = cycle_to_path(tour, 8, costs)
        assert path[0] == 0 and path[-1] == 8 and sorted(path) == list(range(9))
        cycle = sum(costs[a, b] for a, b in itertools.pairwise([*tour, 0]))
        opened = sum(costs[a, b] for a, b in itertools.pairwise(path))
        assert opened <= cycle + costs[0, 8] + 1e-9  # the bound the constant relies on
    assert cycle_to_path([0, 3, 1, 2], 3, costs[:4, :4]) == [0, 2, 1, 3]


def test_fast_tsp_stats_say_when_the_python_search_took_over():
    pytest.importorskip("fast_tsp")
    from maneuver.problems.itinerary.components.local_search import FastTsp

    costs = np.full((30, 30), 1.3)
    costs[1, 2] = costs[2, 1] = 1e9
    costs[0, 5] = costs[5, 0] = 0.7
    np.fill_diagonal(costs, 0.0)
    improver = FastTsp().prepare(PreparedMission.of_terminal_costs(costs))
    found = improver.improve(tuple(range(1, 29)), Budget(time_limit=1).start())
    assert found.stats["engine"] == "local_search"
    assert "cost ratio" in found.stats["fallback_reason"]
    assert sorted(found.order) == list(range(1, 29))


def test_integer_costs_that_fit_keep_their_own_grid() -> None:
    """Weights 1-100 (the thesis' G1): fast-tsp gets the true costs, no rounding."""
    rng = np.random.default_rng(4)
    upper = np.triu(rng.integers(1, 101, (30, 30)).astype(np.float64), 1)
    costs = upper + upper.T

    bounded = bounded_tour_matrix(costs)
    assert bounded.matrix is not None and bounded.scale == 1.0
    big = int(costs[0, -1]) + 1
    inner = np.ones_like(costs, dtype=bool)
    np.fill_diagonal(inner, False)
    inner[0, -1] = inner[-1, 0] = False
    assert np.array_equal(bounded.matrix[inner], costs[inner].astype(np.int64) + big)
    tenths = costs / 10.0  # one decimal: the grid 0.1, still exact
    again = bounded_tour_matrix(tenths)
    assert again.scale == pytest.approx(10.0)
    assert np.array_equal(again.matrix, bounded.matrix)
