"""All-pairs shortest paths, their caches, and the terminal reduction (thesis §3.3.4)."""

from __future__ import annotations

import itertools
import math

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.problems.itinerary.paths import shortest_paths as sp_module
from maneuver.problems.itinerary.paths.reduction import (
    check_feasible,
    expand_order,
    terminal_costs,
)
from maneuver.problems.itinerary.paths.shortest_paths import (
    NO_PREDECESSOR,
    cache_file,
    clear_memory_cache,
    compute_shortest_paths,
    shortest_paths,
)
from maneuver.problems.itinerary.paths.terminals import order_cost


def random_graph(seed: int, n: int, m: int, directed: bool, zero_share: float = 0.3) -> Graph:
    rng = np.random.default_rng(seed)
    tails = rng.integers(0, n, m)
    heads = rng.integers(0, n, m)
    weights = np.where(rng.random(m) < zero_share, 0.0, rng.integers(1, 10, m).astype(float))
    return Graph.from_arrays(list(range(n)), tails, heads, weights, directed=directed)


def path_cost(graph: Graph, path: list[int]) -> float:
    matrix = graph.adjacency_matrix().toarray()
    present = graph.adjacency_matrix(weighted=False).toarray()
    total = 0.0
    for a, b in itertools.pairwise(path):
        assert present[a, b], f"{a}->{b} is not an arc"
        total += matrix[a, b]
    return total


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 14), density=st.floats(0.0, 3.0),
       directed=st.booleans())
def test_distances_match_networkx_dijkstra(seed, n, density, directed):
    graph = random_graph(seed, n, int(density * n) + 1, directed)
    paths = compute_shortest_paths(graph)
    reference = dict(nx.all_pairs_dijkstra_path_length(graph.to_networkx()))
    ids = graph.node_ids
    for i in range(n):
        for j in range(n):
            expected = reference[ids[i]].get(ids[j], math.inf)
            assert paths.dist[i, j] == pytest.approx(expected)
            assert paths.reachable(i, j) == math.isfinite(expected)
            if math.isfinite(expected):
                walk = paths.path(i, j)
                assert walk[0] == i and walk[-1] == j
                assert path_cost(graph, walk) == pytest.approx(expected)
            else:
                with pytest.raises(ValueError):
                    paths.path(i, j)


def test_zero_weight_edges_are_honoured():
    graph = Graph.from_edges(["a", "b", "c"], [("a", "b", 0), ("b", "c", 0), ("a", "c", 5)],
                             directed=True)
    paths = compute_shortest_paths(graph)
    assert paths.dist[0, 2] == 0.0
    assert paths.path(0, 2) == [0, 1, 2]
    assert math.isinf(paths.dist[2, 0])


def test_matrix_types_and_markers():
    graph = Graph.from_edges([0, 1, 2], [(0, 1, 1)])
    paths = compute_shortest_paths(graph)
    assert paths.dist.dtype == np.float64 and paths.pred.dtype == np.int32
    assert paths.pred[0, 0] == NO_PREDECESSOR and paths.pred[0, 2] == NO_PREDECESSOR
    assert paths.pred[0, 1] == 0
    assert paths.path(2, 2) == [2]
    assert not paths.dist.flags.writeable


def test_walk_concatenates_without_repeating_junctions():
    graph = Graph.from_edges(range(5), [(i, i + 1, 1) for i in range(4)])
    paths = compute_shortest_paths(graph)
    assert paths.walk([0, 2, 4, 1]) == [0, 1, 2, 3, 4, 3, 2, 1]
    assert paths.walk([3]) == [3]
    assert paths.walk([]) == []
    assert paths.walk([2, 2, 3]) == [2, 3]
    assert paths.walk_cost([0, 2, 4, 1]) == 7.0


def test_memory_cache_returns_the_same_object():
    clear_memory_cache()
    graph = random_graph(1, 10, 30, False)
    first = shortest_paths(graph)
    twin = Graph.from_arrays(graph.node_ids, graph.edge_tails, graph.edge_heads,
                             graph.edge_weights)
    assert shortest_paths(twin) is first


def test_memory_cache_is_bounded(monkeypatch):
    """Small graphs stay while they fit the byte budget (many graphs in a training
    batch must not be recomputed); beyond it the oldest go, down to the minimum count."""
    clear_memory_cache()
    for seed in range(sp_module.MEMORY_CACHE_SIZE + 3):
        shortest_paths(random_graph(seed, 6, 10, False))
    assert len(sp_module._memory) == sp_module.MEMORY_CACHE_SIZE + 3
    clear_memory_cache()
    monkeypatch.setattr(sp_module, "MEMORY_CACHE_BYTES", 0)
    graphs = [random_graph(seed, 6, 10, False) for seed in range(sp_module.MEMORY_CACHE_SIZE + 3)]
    for graph in graphs:
        shortest_paths(graph)
    assert len(sp_module._memory) == sp_module.MEMORY_CACHE_SIZE
    assert sp_module.cached_shortest_paths(graphs[0]) is None
    assert sp_module.cached_shortest_paths(graphs[-1]) is not None


def test_disk_cache_round_trip(tmp_path, monkeypatch):
    graph = random_graph(2, 12, 40, True)
    clear_memory_cache()
    computed = shortest_paths(graph, cache_dir=tmp_path)
    path = cache_file(graph, tmp_path)
    assert path.exists() and path.name == f"{graph.fingerprint()}.npz"
    clear_memory_cache()

    def fail(_graph):
        raise AssertionError("should have been loaded from disk")

    monkeypatch.setattr(sp_module, "compute_shortest_paths", fail)
    loaded = shortest_paths(graph, cache_dir=tmp_path)
    assert np.array_equal(loaded.dist, computed.dist)
    assert np.array_equal(loaded.pred, computed.pred)


def _write_npz(path, **arrays):
    with open(path, "wb") as stream:
        np.savez(stream, **arrays)


@pytest.mark.parametrize("damage", ["truncate", "garbage", "fingerprint", "dtype", "shape",
                                    "pred_range", "pickle"])
def test_corrupt_disk_cache_is_recomputed(tmp_path, damage):
    graph = random_graph(4, 9, 25, False)
    clear_memory_cache()
    good = shortest_paths(graph, cache_dir=tmp_path)
    path = cache_file(graph, tmp_path)
    content = dict(dist=good.dist, pred=good.pred, fingerprint=np.array(good.fingerprint),
                   version=np.array(sp_module.CACHE_FORMAT_VERSION))
    if damage == "truncate":
        path.write_bytes(path.read_bytes()[:100])
    elif damage == "garbage":
        path.write_bytes(b"not a zip file at all")
    elif damage == "fingerprint":
        _write_npz(path, **{**content, "fingerprint": np.array("0" * 64)})
    elif damage == "dtype":
        _write_npz(path, **{**content, "pred": good.pred.astype(np.int64)})
    elif damage == "shape":
        _write_npz(path, **{**content, "dist": good.dist[:-1]})
    elif damage == "pred_range":
        pred = good.pred.copy()
        pred[0, 1] = 10_000
        _write_npz(path, **{**content, "pred": pred})
    elif damage == "pickle":
        _write_npz(path, **{**content, "dist": np.array([object()], dtype=object)})
    clear_memory_cache()
    again = shortest_paths(graph, cache_dir=tmp_path)
    assert np.array_equal(again.dist, good.dist)
    # the bad file was replaced by a good one
    clear_memory_cache()
    assert sp_module._load(path, graph) is not None


@pytest.mark.parametrize("tamper", ["shorter", "longer", "row", "pred", "unreachable"])
def test_a_tampered_cache_with_a_valid_fingerprint_is_recomputed_with_a_warning(
        tmp_path, capsys, tamper):
    """Wrong numbers under the right fingerprint: verified against the graph, discarded,
    recomputed and rewritten, with one warning line; the solve answers as without."""
    graph = random_graph(5, 14, 40, False)
    clear_memory_cache()
    good = shortest_paths(graph, cache_dir=tmp_path)
    path = cache_file(graph, tmp_path)
    dist, pred = good.dist.copy(), good.pred.copy()
    far = int(np.argmax(dist[0]))
    if tamper == "shorter":
        dist[0, far] *= 0.5
    elif tamper == "longer":
        dist[0, far] += 1.0
    elif tamper == "row":
        dist[3] *= 1.5
        dist[3, 3] = 0.0
    elif tamper == "pred":
        pred[0, far] = next(v for v in range(graph.n) if v not in (far, pred[0, far]))
    else:
        dist[0, far], pred[0, far] = np.inf, sp_module.NO_PREDECESSOR
    _write_npz(path, dist=dist, pred=pred, fingerprint=np.array(good.fingerprint),
               version=np.array(sp_module.CACHE_FORMAT_VERSION))
    clear_memory_cache()
    capsys.readouterr()
    again = shortest_paths(graph, cache_dir=tmp_path)
    warning = capsys.readouterr().err
    assert "does not hold this graph's shortest paths" in warning and str(path) in warning
    assert warning.count("\n") == 1
    assert np.array_equal(again.dist, good.dist) and np.array_equal(again.pred, good.pred)
    clear_memory_cache()
    assert sp_module._load(path, graph) is not None  # rewritten with the right numbers


def test_the_verification_accepts_every_computed_table() -> None:
    for seed in range(6):
        graph = random_graph(seed, 12, 30, seed % 2 == 0)
        found = sp_module.compute_shortest_paths(graph)
        assert sp_module.shortest_path_problem(graph, found.dist, found.pred) is None


# -- reduction ------------------------------------------------------------------------------

def line_graph() -> Graph:
    return Graph.from_edges(["A", "B", "C", "D", "E"],
                            [("A", "B", 1), ("B", "C", 2), ("C", "D", 3), ("D", "E", 4)])


def test_terminal_costs_follow_terminals_convention():
    graph = line_graph()
    mission = Mission.create(graph, "B", "E", ["D", "A", "B"])
    paths = shortest_paths(graph)
    terminals, costs = terminal_costs(mission, paths)
    assert terminals.tolist() == [1, 3, 0, 4]
    assert np.array_equal(costs, paths.dist[np.ix_(terminals, terminals)])
    assert costs[0, 1] == 5 and costs[1, 2] == 6 and costs[2, 3] == 10


def test_expand_order_gives_the_node_walk():
    graph = line_graph()
    mission = Mission.create(graph, "B", "E", ["D", "A"])
    paths = shortest_paths(graph)
    _, costs = terminal_costs(mission, paths)
    walk = expand_order(mission, paths, (2, 1))
    assert [graph.node_ids[i] for i in walk] == ["B", "A", "B", "C", "D", "E"]
    assert path_cost(graph, walk) == order_cost(costs, (2, 1))
    with pytest.raises(ValueError):
        expand_order(mission, paths, (1,))


def test_expand_order_without_mandatory_and_as_a_tour():
    graph = line_graph()
    paths = shortest_paths(graph)
    assert expand_order(Mission.create(graph, "A", "C", []), paths, ()) == [0, 1, 2]
    assert expand_order(Mission.create(graph, "C", "C", []), paths, ()) == [2]
    tour = Mission.create(graph, "C", "C", ["A"])
    assert expand_order(tour, paths, (1,)) == [2, 1, 0, 1, 2]


def test_check_feasible_names_the_nodes():
    graph = Graph.from_edges(["A", "B", "C", "D"], [("A", "B", 1), ("C", "A", 1), ("B", "D", 1)],
                             directed=True)
    paths = shortest_paths(graph)
    assert check_feasible(Mission.create(graph, "A", "D", ["B"]), paths) is None
    reason = check_feasible(Mission.create(graph, "A", "D", ["C"]), paths)
    assert reason == "mandatory node 'C' cannot be reached from start 'A'"
    reason = check_feasible(Mission.create(graph, "A", "C", []), paths)
    assert reason == "destination 'C' cannot be reached from start 'A'"
    reason = check_feasible(Mission.create(graph, "C", "B", ["D"]), paths)
    assert reason == "destination 'B' cannot be reached from mandatory node 'D'"


def test_check_feasible_catches_diverging_branches():
    # A -> B -> D and A -> C -> D: B and C are both reachable and both reach D,
    # but no walk visits both.
    graph = Graph.from_edges(["A", "B", "C", "D"],
                             [("A", "B", 1), ("A", "C", 1), ("B", "D", 1), ("C", "D", 1)],
                             directed=True)
    paths = shortest_paths(graph)
    reason = check_feasible(Mission.create(graph, "A", "D", ["B", "C"]), paths)
    assert reason is not None and "'B'" in reason and "'C'" in reason
    assert check_feasible(Mission.create(graph, "A", "D", ["B"]), paths) is None


def test_check_feasible_agrees_with_exhaustive_search_on_small_digraphs():
    from itertools import permutations

    for seed in range(40):
        graph = random_graph(seed, 6, 9, True)
        paths = shortest_paths(graph)
        rng = np.random.default_rng(seed)
        start, dest = (int(x) for x in rng.integers(0, 6, 2))
        required = [int(x) for x in rng.choice(6, size=3, replace=False)]
        mission = Mission.create(graph, start, dest, required)
        _, costs = terminal_costs(mission, paths)
        k = mission.k
        exists = any(math.isfinite(order_cost(costs, order))
                     for order in permutations(range(1, k + 1)))
        assert (check_feasible(mission, paths) is None) == exists


def test_reduction_refuses_paths_of_another_graph():
    mission = Mission.create(line_graph(), "A", "E", [])
    other = shortest_paths(Graph.from_edges([0, 1], [(0, 1, 1)]))
    with pytest.raises(ValueError, match="another graph"):
        terminal_costs(mission, other)
