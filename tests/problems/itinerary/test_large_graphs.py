"""Road-map sizes: single-source shortest paths instead of all pairs (thesis §3.3.4).

A solve reads shortest paths from its terminals only, so above
``ALL_PAIRS_MAX_NODES`` a mission gets one Dijkstra run per terminal (``O(n·k)``
memory) within its deadline.  Checked here: a 200 000-node graph with ten mandatory
nodes solved by the default stack, its walk and cost recomputed independently, no
``n x n`` array held; the budget honoured; and, on medium graphs (directed and
undirected), the single-source and the all-pairs tables giving the same terminal
costs, optima and walks for every exact order stack and A*.  Weights are integers so
that "the same" can mean bit for bit.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import scipy.sparse
from scipy.sparse.csgraph import dijkstra

from maneuver.budget import Budget
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.problems.itinerary.paths import mission_paths as mission_paths_module
from maneuver.problems.itinerary.paths import shortest_paths as sp_module
from maneuver.problems.itinerary.paths import terminal_paths as tp_module
from maneuver.problems.itinerary.paths.mission_paths import mission_paths
from maneuver.problems.itinerary.paths.path_table import OutOfTime
from maneuver.problems.itinerary.paths.prepared import prepare
from maneuver.problems.itinerary.paths.shortest_paths import (
    ShortestPaths,
    clear_memory_cache,
    compute_shortest_paths,
)
from maneuver.problems.itinerary.paths.terminal_paths import TerminalPaths, clear_row_cache
from maneuver.problems.itinerary.solvers import astar as astar_module
from maneuver.result import Status
from maneuver.stack import load_stack

BIG = 200_000


def sparse_graph(n: int, seed: int, directed: bool = False, extra: float = 0.5) -> Graph:
    """A random spanning tree plus ``extra * n`` random edges, integer weights 1..99.

    Directed: every tree edge in both directions with independent weights (so every
    node reaches every other) and the extra edges one way only (asymmetric costs).
    """
    rng = np.random.default_rng(seed)
    order = rng.permutation(n)
    parents = order[(rng.random(n - 1) * np.arange(1, n)).astype(np.int64)]
    children = order[1:]
    more = int(extra * n)
    tails = [children, rng.integers(0, n, more)]
    heads = [parents, rng.integers(0, n, more)]
    if directed:
        tails.append(parents)
        heads.append(children)
    tails, heads = np.concatenate(tails), np.concatenate(heads)
    weights = rng.integers(1, 100, tails.size).astype(float)
    return Graph.from_arrays(range(n), tails, heads, weights, directed=directed)


def mission_on(graph: Graph, k: int, seed: int) -> Mission:
    nodes = np.random.default_rng(seed).choice(graph.n, k + 2, replace=False).tolist()
    return Mission.create(graph, nodes[0], nodes[1], nodes[2:])


def independent_matrix(graph: Graph) -> scipy.sparse.csr_array:
    """The arcs rebuilt from the edge arrays (not from ``Graph.adjacency_matrix``)."""
    tails, heads, weights = graph.edge_tails, graph.edge_heads, graph.edge_weights
    if not graph.directed:
        tails, heads = np.concatenate([tails, heads]), np.concatenate([heads, tails])
        weights = np.concatenate([weights, weights])
    return scipy.sparse.csr_array((weights, (tails, heads)), shape=(graph.n, graph.n))


def arc_cost(graph: Graph, a: int, b: int) -> float:
    """Weight of the arc ``a -> b``; fails the test when there is none."""
    lo, hi = graph.out_indptr[a], graph.out_indptr[a + 1]
    hits = np.flatnonzero(graph.out_indices[lo:hi] == b)
    assert hits.size, f"the walk steps from {a} to {b} without an arc"
    return float(graph.out_weights[lo + hits[0]])


def held_karp_reference(costs: np.ndarray) -> float:
    """Plain Held-Karp over the terminal matrix (start 0, mandatory 1..k, dest k + 1)."""
    k = costs.shape[0] - 2
    if k == 0:
        return float(costs[0, 1])
    best = {(1 << i, i): costs[0, i + 1] for i in range(k)}
    for size in range(2, k + 1):
        for subset in itertools.combinations(range(k), size):
            mask = sum(1 << i for i in subset)
            for last in subset:
                rest = mask & ~(1 << last)
                best[(mask, last)] = min(best[(rest, j)] + costs[j + 1, last + 1]
                                         for j in subset if j != last)
    full = (1 << k) - 1
    return min(best[(full, i)] + costs[i + 1, k + 1] for i in range(k))


def check_solution(mission: Mission, result, matrix: scipy.sparse.csr_array) -> None:
    """A walk start..dest through every mandatory node, whose cost (from the arcs) is
    what the result says and the optimum of independently computed terminal costs."""
    graph = mission.graph
    index = graph.index
    path = [index[v] for v in result.solution["path"]]
    assert path[0] == mission.start_index and path[-1] == mission.dest_index
    assert set(mission.mandatory_indices.tolist()) <= set(path)
    walked = sum(arc_cost(graph, a, b) for a, b in itertools.pairwise(path))
    assert walked == result.objective == result.solution["cost"]
    terminals = [mission.start_index, *mission.required_indices.tolist(), mission.dest_index]
    costs = dijkstra(matrix, directed=True, indices=terminals)[:, terminals]
    assert result.objective == held_karp_reference(costs)
    # the walk follows shortest paths between the mandatory nodes in its visiting order
    stops = [mission.start_index, *(index[v] for v in result.solution["order"]
                                    if index[v] not in (mission.start_index,
                                                        mission.dest_index)),
             mission.dest_index]
    position = {t: i for i, t in enumerate(terminals)}
    legs = sum(costs[position[a], position[b]] for a, b in itertools.pairwise(stops))
    assert legs == result.objective


@pytest.fixture(scope="module")
def big_graph() -> Graph:
    return sparse_graph(BIG, seed=11)


#: Every test starts and ends with empty shortest-path caches (conftest.py).
pytestmark = pytest.mark.usefixtures("fresh_path_caches")


def test_default_stack_solves_a_200k_node_graph_with_ten_mandatory_nodes(pm, big_graph):
    mission = mission_on(big_graph, 10, seed=1)
    result = load_stack("itinerary", host=pm).solve(mission, Budget(time_limit=120))
    assert result.status is Status.OPTIMAL, result.message
    check_solution(mission, result, independent_matrix(big_graph))


def test_the_big_preparation_holds_no_n_by_n_array(big_graph):
    mission = mission_on(big_graph, 10, seed=2)
    prepared = prepare(mission)  # no deadline: no time limit either
    assert isinstance(prepared.paths, TerminalPaths)
    assert sorted(prepared.paths.sources) == sorted(prepared.terminals.tolist())
    arrays = list(prepared.paths.arrays())
    assert len(arrays) == 2 * 12
    assert all(a.shape == (BIG,) for a in arrays)
    assert prepared.costs.shape == (12, 12)
    to_targets = prepared.paths.distances_to(prepared.terminals[1:])
    assert to_targets.shape == (BIG, 11)
    assert len(list(prepared.paths.arrays())) == 2 * 12  # undirected: the forward rows
    assert sp_module.cached_shortest_paths(big_graph) is None


def test_the_budget_stops_the_shortest_paths_between_two_runs(pm, big_graph):
    mission = mission_on(big_graph, 10, seed=3)
    result = load_stack("itinerary", host=pm).solve(mission, Budget(time_limit=0.01))
    assert result.status is Status.UNKNOWN
    assert "budget ran out while computing shortest paths" in result.message
    assert "prepare_seconds" in result.stats


def test_rows_are_reused_by_the_next_mission_on_the_graph(big_graph):
    first = mission_on(big_graph, 4, seed=4)
    prepare(first)
    second = Mission.create(big_graph, first.start, first.dest,
                            [*first.mandatory[:2], *mission_on(big_graph, 2, seed=5).mandatory])
    prepared = prepare(second)
    assert prepared.paths.runs == 2  # start, dest and two mandatory nodes came back


def test_the_row_cache_is_bounded(monkeypatch):
    graph = sparse_graph(3000, seed=6)
    row = 3000 * (8 + 4)
    monkeypatch.setattr(tp_module, "ROW_CACHE_BYTES", 5 * row)
    TerminalPaths(graph).compute(range(20))
    assert len(tp_module._rows) == 5 and tp_module._row_bytes == 5 * row


# -- the same answers whichever table ---------------------------------------------------

MEDIUM = 3000
STACKS = ("itinerary", "itinerary/dp", "itinerary/bnb", "itinerary/astar")


def solve_all(pm, missions, threshold, monkeypatch):
    monkeypatch.setattr(sp_module, "ALL_PAIRS_MAX_NODES", threshold)
    clear_memory_cache()
    clear_row_cache()
    stacks = {name: load_stack(name, host=pm) for name in STACKS}
    tables, answers = [], []
    for mission in missions:
        prepared = prepare(mission, Budget(time_limit=600).start())
        tables.append((type(prepared.paths), prepared.costs, prepared.infeasible_reason))
        answers.append({name: stack.solve(mission, Budget(time_limit=120))
                        for name, stack in stacks.items()})
    return tables, answers


@pytest.mark.parametrize("directed", [False, True])
def test_single_source_and_all_pairs_give_the_same_solves(pm, monkeypatch, directed):
    graph = sparse_graph(MEDIUM, seed=7 + directed, directed=directed)
    missions = [mission_on(graph, k, seed=20 + k) for k in (0, 3, 6, 8)]
    single, single_answers = solve_all(pm, missions, MEDIUM - 1, monkeypatch)
    pairs, pair_answers = solve_all(pm, missions, MEDIUM, monkeypatch)
    assert {kind for kind, _, _ in single} == {TerminalPaths}
    assert {kind for kind, _, _ in pairs} == {ShortestPaths}
    matrix = independent_matrix(graph)
    for mission, (_, c1, r1), (_, c2, r2), a1, a2 in zip(
            missions, single, pairs, single_answers, pair_answers, strict=True):
        assert np.array_equal(c1, c2) and r1 == r2 is None
        for name in STACKS:
            assert a1[name].status is Status.OPTIMAL, (name, a1[name].message)
            assert a1[name].solution == a2[name].solution, name
            if name == "itinerary/astar":  # the same heuristic values: the same search
                assert a1[name].stats.get("states_expanded") == a2[name].stats.get(
                    "states_expanded")
            check_solution(mission, a1[name], matrix)


def test_infeasible_directed_missions_get_the_same_reason(monkeypatch):
    # a directed path 0 -> 1 -> ... -> n-1: nothing goes back
    n = 2500
    graph = Graph.from_arrays(range(n), np.arange(n - 1), np.arange(1, n), np.ones(n - 1),
                              directed=True)
    missions = [Mission.create(graph, 10, 2000, [5]), Mission.create(graph, 10, 5, []),
                Mission.create(graph, 10, 2000, [2400]), Mission.create(graph, 10, 2000, [20])]
    reasons, kinds = [], []
    for threshold in (n - 1, n):
        monkeypatch.setattr(sp_module, "ALL_PAIRS_MAX_NODES", threshold)
        clear_memory_cache()
        clear_row_cache()
        prepared = [prepare(m, Budget(time_limit=600).start()) for m in missions]
        reasons.append([p.infeasible_reason for p in prepared])
        kinds.append({type(p.paths) for p in prepared})
    assert kinds == [{TerminalPaths}, {ShortestPaths}]
    assert reasons[0] == reasons[1]
    assert reasons[0][:3] == ["mandatory node 5 cannot be reached from start 10",
                              "destination 5 cannot be reached from start 10",
                              "destination 2000 cannot be reached from mandatory node 2400"]
    assert reasons[0][3] is None


def test_astar_on_a_directed_graph_above_the_threshold_with_lazy_vectors(pm, monkeypatch):
    graph = sparse_graph(MEDIUM, seed=9, directed=True)
    mission = mission_on(graph, 6, seed=30)
    stack = load_stack("itinerary/astar", host=pm)
    reference = load_stack("itinerary/dp", host=pm).solve(mission)
    monkeypatch.setattr(sp_module, "ALL_PAIRS_MAX_NODES", MEDIUM - 1)
    eager = stack.solve(mission, Budget(time_limit=120))
    monkeypatch.setattr(astar_module, "VECTOR_CACHE_ENTRIES", 2 * MEDIUM)  # two vectors
    made = []
    original = astar_module._LazyVector

    class CountedLazyVector(original):
        def __init__(self, *args):
            made.append(args)
            super().__init__(*args)

    monkeypatch.setattr(astar_module, "_LazyVector", CountedLazyVector)
    lazy = stack.solve(mission, Budget(time_limit=120))
    assert made  # the lazy vectors did serve
    assert eager.status is lazy.status is Status.OPTIMAL
    assert eager.solution == lazy.solution
    assert eager.stats["states_expanded"] == lazy.stats["states_expanded"]
    assert eager.objective == reference.objective
    check_solution(mission, eager, independent_matrix(graph))
    table = prepare(mission).paths
    assert isinstance(table, TerminalPaths)
    table.distances_to(table.sources)
    assert all(a.shape == (MEDIUM,) for a in table.arrays())


# -- the all-pairs table under a budget ---------------------------------------------------

def test_all_pairs_in_chunks_with_known_rows_equal_one_run(monkeypatch):
    graph = sparse_graph(400, seed=12, directed=True)
    plain = compute_shortest_paths(graph)
    table = TerminalPaths(graph)
    table.compute([3, 399, 17])
    monkeypatch.setattr(sp_module, "_CHUNK_ENTRIES", 400 * 7)
    chunked = compute_shortest_paths(graph, Budget(time_limit=600).start(),
                                     known=table.forward_rows())
    assert np.array_equal(plain.dist, chunked.dist)
    assert np.array_equal(plain.pred, chunked.pred)


def test_all_pairs_stop_at_the_deadline():
    graph = sparse_graph(400, seed=13)
    deadline = Budget(time_limit=1e-9).start()
    with pytest.raises(OutOfTime):
        compute_shortest_paths(graph, deadline)


def test_a_small_graph_with_a_budget_gets_its_all_pairs_cached():
    graph = sparse_graph(300, seed=14)
    mission = mission_on(graph, 4, seed=15)
    table = mission_paths(mission, Budget(time_limit=600).start())
    assert isinstance(table, ShortestPaths)
    assert sp_module.cached_shortest_paths(graph) is table
    assert np.array_equal(table.dist, compute_shortest_paths(graph).dist)


def test_a_small_graph_without_room_for_all_pairs_keeps_the_terminal_rows(monkeypatch):
    graph = sparse_graph(300, seed=16)
    mission = mission_on(graph, 4, seed=17)
    monkeypatch.setattr(mission_paths_module, "ALL_PAIRS_BUDGET_SHARE", 0.0)
    table = mission_paths(mission, Budget(time_limit=600).start())
    assert isinstance(table, TerminalPaths)
    assert sp_module.cached_shortest_paths(graph) is None
    assert math.isfinite(table.walk_cost(table.sources))


def test_a_small_graph_reads_its_all_pairs_from_the_disk_cache(tmp_path, monkeypatch):
    graph = sparse_graph(300, seed=18)
    mission = mission_on(graph, 3, seed=19)
    monkeypatch.setenv("MANEUVER_CACHE_DIR", str(tmp_path))
    first = prepare(mission, Budget(time_limit=600).start())
    assert isinstance(first.paths, ShortestPaths)
    assert sp_module.cache_file(graph, tmp_path).exists()
    clear_memory_cache()
    clear_row_cache()

    def fail(*_args, **_kwargs):
        raise AssertionError("should have been loaded from disk")

    monkeypatch.setattr(sp_module, "compute_shortest_paths", fail)
    monkeypatch.setattr(TerminalPaths, "compute", fail)
    again = prepare(mission, Budget(time_limit=600).start())
    assert np.array_equal(again.costs, first.costs)


def test_a_large_graph_ignores_the_disk_cache(tmp_path, monkeypatch):
    graph = sparse_graph(300, seed=20)
    mission = mission_on(graph, 3, seed=21)
    monkeypatch.setenv("MANEUVER_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(sp_module, "ALL_PAIRS_MAX_NODES", 299)
    assert isinstance(prepare(mission).paths, TerminalPaths)
    assert list(tmp_path.iterdir()) == []
