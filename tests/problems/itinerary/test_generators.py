"""Seeded graph and instance generators (thesis §3.2.3.1 Algorithm 1, §4.3.2, §4.3.3)."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from maneuver.problems.itinerary.generators import (
    algorithm1_instances,
    longest_pairs,
    random_connected_graph,
    terrain_graph,
    uniform_instances,
)
from maneuver.problems.itinerary.model import Graph
from maneuver.problems.itinerary.paths.reduction import check_feasible
from maneuver.problems.itinerary.paths.shortest_paths import shortest_paths

FAST = settings(max_examples=25, deadline=None)


def edges_of(graph: Graph) -> list[tuple[int, int, float]]:
    return list(zip(graph.edge_tails.tolist(), graph.edge_heads.tolist(),
                    graph.edge_weights.tolist(), strict=True))


def connected(graph: Graph) -> bool:
    nxg = graph.to_networkx()
    return nx.is_strongly_connected(nxg) if graph.directed else nx.is_connected(nxg)


# -- random connected graphs (§4.3.3) -----------------------------------------------------

@FAST
@given(n=st.integers(1, 40), p=st.floats(0, 1), seed=st.integers(0, 2**32),
       directed=st.booleans(), low=st.integers(0, 5), span=st.integers(0, 50))
def test_random_graph_is_connected_reproducible_and_in_range(n, p, seed, directed, low, span):
    weight_range = (low, low + span)
    graph = random_connected_graph(n, p, seed, weight_range, directed=directed)
    assert graph.n == n and graph.node_ids == tuple(range(n))
    assert graph.directed == directed
    assert connected(graph)
    weights = graph.edge_weights
    assert ((weights >= low) & (weights <= low + span)).all()
    assert np.array_equal(weights, np.round(weights))
    again = random_connected_graph(n, p, seed, weight_range, directed=directed)
    assert again.fingerprint() == graph.fingerprint()


def test_random_graph_extremes():
    assert random_connected_graph(20, 0.0, 1).m == 19  # only the spanning tree
    assert random_connected_graph(20, 0.0, 1, directed=True).m == 20  # only the cycle
    assert random_connected_graph(20, 1.0, 1).m == 190
    assert random_connected_graph(20, 1.0, 1, directed=True).m == 380
    assert random_connected_graph(1, 0.5, 1).m == 0


def test_random_graph_seed_matters_and_generator_accepted():
    one = random_connected_graph(30, 0.2, 1)
    assert one.fingerprint() != random_connected_graph(30, 0.2, 2).fingerprint()
    rng = np.random.default_rng(1)
    first, second = random_connected_graph(30, 0.2, rng), random_connected_graph(30, 0.2, rng)
    assert first.fingerprint() != second.fingerprint()  # a Generator is consumed, not reset
    assert (random_connected_graph(30, 0.2, np.random.default_rng(5)).fingerprint()
            == random_connected_graph(30, 0.2, np.random.default_rng(5)).fingerprint())


def test_thesis_size_graph_is_fast_and_has_the_right_density():
    graph = random_connected_graph(1000, 0.1, 7)  # thesis §4.3.3
    pairs = 1000 * 999 // 2
    expected = 0.1 * pairs
    assert abs(graph.m - expected) < 5 * math.sqrt(expected) + 1000  # tree adds <= 999
    assert graph.edge_weights.min() >= 1 and graph.edge_weights.max() <= 100
    assert len(np.unique(graph.edge_weights)) == 100


@pytest.mark.parametrize("kwargs", [{"p": 1.5}, {"p": -0.1}, {"n": 0},
                                    {"weight_range": (5, 1)}, {"weight_range": (-1, 3)},
                                    {"weight_range": (1.5, 3)}])
def test_random_graph_bad_arguments(kwargs):
    arguments = {"n": 10, "p": 0.1, "seed": 0, **kwargs}
    with pytest.raises(ValueError):
        random_connected_graph(**arguments)


def test_seed_must_be_given():
    with pytest.raises(TypeError):
        random_connected_graph(5, 0.5, None)


# -- terrain graphs -----------------------------------------------------------------------

@settings(max_examples=15, deadline=None)
@given(n=st.integers(1, 60), seed=st.integers(0, 2**32),
       method=st.sampled_from(["delaunay", "geometric"]))
def test_terrain_graph_connected_with_euclidean_weights(n, seed, method):
    graph = terrain_graph(n, seed, method=method)
    assert graph.n == n and connected(graph)
    assert graph.positions.shape == (n, 2)
    assert (graph.positions >= 0).all() and (graph.positions <= 1000).all()
    tails, heads = graph.edge_tails, graph.edge_heads
    lengths = np.linalg.norm(graph.positions[tails] - graph.positions[heads], axis=1)
    assert np.allclose(graph.edge_weights, np.round(lengths, 1))
    assert terrain_graph(n, seed, method=method).fingerprint() == graph.fingerprint()


def test_delaunay_terrain_is_planar():
    graph = terrain_graph(60, 3)
    planar, _ = nx.check_planarity(graph.to_networkx())
    assert planar
    assert graph.m <= 3 * 60 - 6


def test_geometric_terrain_joins_components_with_a_tiny_radius():
    graph = terrain_graph(30, 4, method="geometric", radius=1e-6)
    assert connected(graph) and graph.m == 29


def test_terrain_bad_method():
    with pytest.raises(ValueError, match="unknown method"):
        terrain_graph(10, 0, method="voronoi")


# -- Algorithm 1 (§3.2.3.1) -------------------------------------------------------------------

def check_selection_rule(dist: np.ndarray, mission, ratio: float = 0.5) -> None:
    """Each mandatory node is among the farthest ``ratio`` share from the previous one."""
    n = dist.shape[0]
    remaining = set(range(n)) - {mission.start_index, mission.dest_index}
    previous = mission.start_index
    for node in mission.mandatory_indices.tolist():
        assert node in remaining
        costs = sorted((dist[previous, c] for c in remaining), reverse=True)
        keep = math.ceil(ratio * len(costs))
        assert dist[previous, node] >= costs[keep - 1]
        remaining.remove(node)
        previous = node


@FAST
@given(n=st.integers(3, 14), seed=st.integers(0, 2**32), data=st.data())
def test_algorithm1_instances(n, seed, data):
    graph = random_connected_graph(n, 0.3, seed)
    delta = data.draw(st.integers(0, n - 2), label="delta")
    gamma = data.draw(st.integers(0, 3), label="gamma")
    paths = shortest_paths(graph)
    missions = algorithm1_instances(graph, gamma, delta, seed, sp=paths)
    pairs = n * (n - 1)
    kept = math.ceil(0.1 * pairs)
    assert len(missions) == kept * gamma
    for mission in missions:
        assert mission.start != mission.dest
        assert len(mission.mandatory) == delta == len(set(mission.mandatory))
        assert mission.start not in mission.mandatory and mission.dest not in mission.mandatory
        assert mission.k == delta
        check_selection_rule(paths.dist, mission)
    # the chosen pairs really are the longest ones
    chosen = {(m.start_index, m.dest_index) for m in missions}
    if gamma:
        assert len(chosen) == kept
        others = [paths.dist[i, j] for i in range(n) for j in range(n)
                  if i != j and (i, j) not in chosen]
        assert min(paths.dist[i, j] for i, j in chosen) >= max(others, default=-1)
    again = algorithm1_instances(graph, gamma, delta, seed, sp=paths)
    assert [(m.start, m.dest, m.mandatory) for m in again] == [
        (m.start, m.dest, m.mandatory) for m in missions]


def test_algorithm1_pairs_come_longest_first_with_gamma_each():
    graph = random_connected_graph(12, 0.3, 5)
    paths = shortest_paths(graph)
    missions = algorithm1_instances(graph, 2, 3, 0)
    pairs = longest_pairs(paths.dist)
    expected = [tuple(p) for p in pairs.tolist() for _ in range(2)]
    assert [(m.start_index, m.dest_index) for m in missions] == expected
    costs = [paths.dist[i, j] for i, j in pairs.tolist()]
    assert costs == sorted(costs, reverse=True)


def test_algorithm1_seed_changes_the_choice():
    graph = random_connected_graph(30, 0.2, 1)
    one = algorithm1_instances(graph, 3, 6, 1)
    two = algorithm1_instances(graph, 3, 6, 2)
    assert [m.mandatory for m in one] != [m.mandatory for m in two]


def test_algorithm1_mandatory_ratio_one_is_uniform_over_all_candidates():
    # with ratio 1 the first pick may be any candidate, including the closest one
    graph = Graph.from_edges(range(5), [(0, 1, 1), (1, 2, 1), (2, 3, 1), (3, 4, 1)])
    firsts = {m.mandatory[0] for m in algorithm1_instances(graph, 60, 1, 0, pair_ratio=0.1,
                                                           mandatory_ratio=1.0)}
    assert firsts == {1, 2, 3}
    narrow: dict[int, set[int]] = {}
    for mission in algorithm1_instances(graph, 60, 1, 0):
        narrow.setdefault(mission.start, set()).add(mission.mandatory[0])
    assert narrow == {0: {2, 3}, 4: {1, 2}}  # the farther half (ceil) of {1, 2, 3}


def test_algorithm1_max_pairs():
    graph = random_connected_graph(20, 0.2, 3)
    all_pairs = {tuple(p) for p in longest_pairs(shortest_paths(graph).dist).tolist()}
    missions = algorithm1_instances(graph, 2, 4, 0, max_pairs=5)
    chosen = [(m.start_index, m.dest_index) for m in missions]
    assert len(missions) == 10 and len(set(chosen)) == 5 and set(chosen) <= all_pairs


def test_algorithm1_on_a_weakly_connected_digraph_is_feasible():
    # two strongly connected blocks joined one way: many pairs cannot be joined
    edges = [(i, (i + 1) % 5, 1 + i) for i in range(5)]
    edges += [(5 + i, 5 + (i + 1) % 5, 2) for i in range(5)]
    edges += [(2, 7, 3)]
    graph = Graph.from_edges(range(10), edges, directed=True)
    paths = shortest_paths(graph)
    missions = algorithm1_instances(graph, 3, 3, 0, pair_ratio=0.5)
    assert missions
    for mission in missions:
        assert np.isfinite(paths.dist[mission.start_index, mission.dest_index])
        assert check_feasible(mission, paths) is None
        assert len(set(mission.mandatory)) == 3


@pytest.mark.parametrize("kwargs", [{"delta": 9}, {"delta": -1}, {"gamma": -1},
                                    {"pair_ratio": 0}, {"mandatory_ratio": 1.5}])
def test_algorithm1_bad_arguments(kwargs):
    graph = random_connected_graph(10, 0.3, 0)
    arguments = {"gamma": 1, "delta": 2, "seed": 0, **kwargs}
    with pytest.raises(ValueError):
        algorithm1_instances(graph, **arguments)


def test_algorithm1_delta_message():
    with pytest.raises(ValueError, match="at most n - 2 = 8"):
        algorithm1_instances(random_connected_graph(10, 0.3, 0), 1, 9, 0)


def test_algorithm1_refuses_paths_of_another_graph():
    graph = random_connected_graph(10, 0.3, 0)
    other = shortest_paths(random_connected_graph(10, 0.3, 1))
    with pytest.raises(ValueError, match="another graph"):
        algorithm1_instances(graph, 1, 2, 0, sp=other)


# -- uniform instances (§4.3.2) ---------------------------------------------------------------

@FAST
@given(n=st.integers(2, 20), seed=st.integers(0, 2**32), data=st.data())
def test_uniform_instances(n, seed, data):
    graph = random_connected_graph(n, 0.3, seed)
    low = data.draw(st.integers(0, n - 2), label="low")
    high = data.draw(st.integers(low, n - 2), label="high")
    missions = uniform_instances(graph, 10, (low, high), seed)
    assert len(missions) == 10
    for mission in missions:
        assert mission.start != mission.dest
        assert low <= len(mission.mandatory) <= high
        assert len(set(mission.mandatory)) == len(mission.mandatory) == mission.k
    again = uniform_instances(graph, 10, (low, high), seed)
    assert [(m.start, m.dest, m.mandatory) for m in again] == [
        (m.start, m.dest, m.mandatory) for m in missions]


def test_uniform_instances_cover_every_node():
    graph = random_connected_graph(6, 0.5, 0)
    missions = uniform_instances(graph, 400, 2, 0)
    assert {m.start for m in missions} == set(range(6))
    assert {m.dest for m in missions} == set(range(6))
    assert {v for m in missions for v in m.mandatory} == set(range(6))
    assert all(len(m.mandatory) == 2 for m in missions)


def test_uniform_instances_on_a_weak_digraph_are_feasible():
    graph = Graph.from_edges(range(4), [(0, 1, 1), (1, 2, 1), (2, 3, 1)], directed=True)
    paths = shortest_paths(graph)
    missions = uniform_instances(graph, 20, (0, 1), 0)
    assert all(check_feasible(m, paths) is None for m in missions)
    with pytest.raises(ValueError, match="no feasible instance"):
        uniform_instances(Graph.from_edges(range(4), [], directed=True), 1, 1, 0,
                          max_attempts=20)


@pytest.mark.parametrize("n_mandatory", [9, (3, 2), -1, (0, 9)])
def test_uniform_instances_bad_size(n_mandatory):
    with pytest.raises(ValueError):
        uniform_instances(random_connected_graph(10, 0.3, 0), 1, n_mandatory, 0)


def test_algorithm1_max_instances_is_a_prefix_of_the_full_list() -> None:
    """``--count`` on a big graph draws only what it writes (a 1000-node graph has
    ~10^5 kept pairs), and the missions are the first ones of the full list."""
    from maneuver.problems.itinerary.generators import algorithm1_instances, random_connected_graph

    graph = random_connected_graph(40, 0.2, 1)
    full = algorithm1_instances(graph, 3, 5, 2)
    for limit in (1, 4, 7, len(full) + 5):
        assert algorithm1_instances(graph, 3, 5, 2, max_instances=limit) == full[:limit]
