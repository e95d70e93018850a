"""The terminal matrix at scale (thesis §3.3.4): exact candidate legs, the walk priced
exactly, and the region bound (Mehlhorn 1988) checked against the full matrix."""

from __future__ import annotations

import math

import numpy as np
import pytest

from maneuver.budget import Budget
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.components import large_missions
from maneuver.problems.itinerary.components.local_search import FastTsp
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.problems.itinerary.paths.candidate_legs import candidate_legs, terminal_regions
from maneuver.problems.itinerary.paths.prepared import prepare
from maneuver.problems.itinerary.paths.reduction import terminal_nodes
from maneuver.problems.itinerary.paths.shortest_paths import clear_memory_cache
from maneuver.problems.itinerary.paths.terminal_paths import clear_row_cache
from maneuver.problems.itinerary.results import path_cost
from maneuver.problems.itinerary.solvers.bounds import minimum_spanning_tree_weight
from maneuver.problems.itinerary.solvers.path_lagrangian import penalised_tree
from maneuver.problems.itinerary.solvers.region_bound import region_held_karp_bound, region_tree
from maneuver.problems.itinerary.testing import brute_force_order
from maneuver.stack import stack_from_text


def _random_graph(n: int, seed: int) -> Graph:
    """A connected sparse graph without positions (a tree plus random chords), with
    integer weights so that equal-cost paths and ties occur."""
    rng = np.random.default_rng(seed)
    tails = [int(rng.integers(0, i)) for i in range(1, n)]
    heads = list(range(1, n))
    for _ in range(n):
        a, b = (int(x) for x in rng.choice(n, 2, replace=False))
        tails.append(a)
        heads.append(b)
    pairs = {(min(a, b), max(a, b)) for a, b in zip(tails, heads, strict=True)}
    tails, heads = (np.array(side) for side in zip(*sorted(pairs), strict=True))
    weights = rng.integers(1, 10, tails.size).astype(np.float64)
    return Graph.from_arrays(list(range(n)), tails, heads, weights)


def _graphs() -> list[Graph]:
    return [generators.terrain_graph(150, seed=1), generators.terrain_graph(220, seed=4),
            _random_graph(120, seed=2), _random_graph(90, seed=7)]


def _mission(graph: Graph, k: int, seed: int) -> Mission:
    return generators.uniform_instances(graph, 1, k, seed=seed)[0]


@pytest.mark.parametrize("graph", _graphs())
def test_the_region_tree_is_the_terminal_matrix_spanning_tree(graph: Graph) -> None:
    """Mehlhorn: the joins' spanning tree weighs what the matrix's does, under any
    penalties (the pendant edges of region_bound's docstring)."""
    rng = np.random.default_rng(graph.n)
    for k in (3, 12, 30):
        mission = _mission(graph, k, seed=k)
        prepared = prepare(mission)
        costs, terminals = prepared.costs, prepared.terminals
        tree, _ = region_tree(terminal_regions(graph, terminals), terminals.size)
        assert tree == pytest.approx(minimum_spanning_tree_weight(costs), rel=1e-12)
        penalties = rng.uniform(0, 5, terminals.size)
        penalised, _ = region_tree(terminal_regions(graph, terminals, penalties),
                                   terminals.size)
        assert penalised == pytest.approx(penalised_tree(costs, penalties)[0], rel=1e-12)


@pytest.mark.parametrize("graph", _graphs())
def test_the_region_bound_never_exceeds_the_brute_force_optimum(graph: Graph) -> None:
    for seed in range(4):
        mission = _mission(graph, 2 + seed, seed=seed)
        prepared = prepare(mission)
        best = brute_force_order(prepared.costs)
        terminals = prepared.terminals
        regions = terminal_regions(graph, terminals)
        legs = candidate_legs(graph, terminals, regions).legs
        for steer in (None, legs):  # the region trees alone, or steered by the legs
            found = region_held_karp_bound(graph, terminals, best.cost,
                                           Budget(time_limit=5).start(), regions, steer,
                                           max_steps=200)
            assert math.isfinite(found.bound)
            assert found.bound <= best.cost + 1e-9 * max(1.0, best.cost)
            assert found.bound >= region_tree(regions, terminals.size)[0] - 1e-9


@pytest.mark.parametrize("graph", _graphs())
def test_every_candidate_leg_is_exact_and_its_walk_a_shortest_path(graph: Graph) -> None:
    mission = _mission(graph, 40, seed=3)
    prepared = prepare(mission)
    terminals = terminal_nodes(mission)
    regions = terminal_regions(graph, terminals)
    paths = candidate_legs(graph, terminals, regions)
    tails = np.repeat(np.arange(terminals.size), np.diff(paths.legs.indptr))
    # a leg read from either end's row: the same path summed the other way round
    assert np.allclose(paths.legs.costs, prepared.costs[tails, paths.legs.heads],
                       rtol=1e-12, atol=0.0)
    assert paths.legs.count >= regions.pairs.shape[0]  # about the region pairs, both ways
    for a, b in zip(tails[::7].tolist(), paths.legs.heads[::7].tolist(), strict=True):
        walk = paths.path(int(terminals[a]), int(terminals[b]))
        assert walk[0] == terminals[a] and walk[-1] == terminals[b]
        assert path_cost(prepared, walk) == pytest.approx(prepared.costs[a, b])
    assert paths.on_demand == 0


class _Context:
    def __init__(self, seconds: float) -> None:
        self.deadline = Budget(time_limit=seconds).start()

    def report_incumbent(self, objective: float, source: str) -> None:
        pass


@pytest.mark.parametrize("graph", _graphs())
def test_the_reported_cost_is_the_walks_and_the_walk_solves_the_mission(graph: Graph) -> None:
    pytest.importorskip("fast_tsp")
    mission = _mission(graph, 35, seed=5)
    result = large_missions.solve_on_candidates(mission, _Context(1.0), FastTsp())
    prepared = prepare(mission)
    walk = [graph.index[node] for node in result.solution["path"]]
    assert walk[0] == mission.start_index and walk[-1] == mission.dest_index
    assert set(mission.required_indices.tolist()) <= set(walk)
    assert result.objective == pytest.approx(path_cost(prepared, walk), rel=1e-12)
    best = brute_force_order(prepared.costs) if mission.required_indices.size <= 8 else None
    assert best is None or result.objective >= best.cost - 1e-9
    assert result.bound is not None and result.bound <= result.objective + 1e-9
    assert result.stats["table"] == "candidates"


def _forcing_stack() -> object:
    """The default stack with the candidate mode from 50 mandatory nodes and a
    matrix share so small that any measured row passes it."""
    return stack_from_text(
        'problem = "itinerary"\n[solver]\nname = "auto"\ncandidates_from = 50\n'
        'matrix_share = 1e-9\n[[heuristics]]\nname = "fast_tsp"\n'
        'fallback = "local_search"\n', "candidates")


def test_the_forced_candidate_mode_agrees_with_the_full_matrix() -> None:
    pytest.importorskip("fast_tsp")
    graph = generators.terrain_graph(1500, seed=3)
    shipped = stack_from_text('problem = "itinerary"\n[solver]\nname = "auto"\n'
                              '[[heuristics]]\nname = "fast_tsp"\n', "shipped")
    forced = _forcing_stack()
    for seed in (1, 2):
        mission = _mission(graph, 200, seed=seed)
        clear_row_cache()  # rows memoized by an earlier solve make the matrix cheap,
        clear_memory_cache()  # and so do the all-pairs matrices of an earlier test
        sparse = forced.solve(mission, Budget(time_limit=2))
        full = shipped.solve(mission, Budget(time_limit=2))
        assert "table" not in full.stats
        assert sparse.stats["table"] == "candidates"
        assert sparse.objective <= 1.03 * full.objective
        assert sparse.bound <= full.objective + 1e-9
        assert sparse.bound <= sparse.objective
        assert sparse.bound >= 0.9 * full.bound


def test_without_a_time_limit_or_below_the_size_the_matrix_is_used() -> None:
    clear_row_cache()
    graph = generators.terrain_graph(300, seed=2)
    mission = _mission(graph, 60, seed=1)
    assert not large_missions.wants_candidate_legs(mission, Budget().start(), 50, 1e-9)
    assert not large_missions.wants_candidate_legs(mission, Budget(time_limit=5).start(),
                                                   61, 1e-9)
    assert large_missions.wants_candidate_legs(mission, Budget(time_limit=5).start(),
                                               60, 1e-9)
    directed = Graph.from_arrays(list(range(3)), np.array([0, 1]), np.array([1, 2]),
                                 np.array([1.0, 1.0]), directed=True)
    small = Mission(directed, 0, 2, [1])
    assert not large_missions.wants_candidate_legs(small, Budget(time_limit=5).start(), 1,
                                                   1e-9)
