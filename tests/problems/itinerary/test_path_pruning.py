"""Rows on a dense graph run on its arcs less those on no shortest path (thesis §3.3.4).

Checked against scipy's plain Dijkstra on the whole graph: the terminal cost matrix
of a pruned table is the same bit for bit (integer weights with many ties, zero
weights, continuous and one-decimal float weights; undirected and directed), every
walk it expands steps over arcs of the graph and costs exactly its matrix entry, and
the pruning did drop most arcs (so these checks exercise it).  Then: the rounding
margin is what keeps float distances exact (a graph where a plain strict comparison
changes a distance), the all-pairs table built through the pruned rows, the memo and
the deadline, and sparse graphs left alone.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.sparse.csgraph import dijkstra

from maneuver.budget import Budget
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.problems.itinerary.paths import mission_paths as mission_paths_module
from maneuver.problems.itinerary.paths import pruning
from maneuver.problems.itinerary.paths import shortest_paths as sp_module
from maneuver.problems.itinerary.paths.mission_paths import mission_paths
from maneuver.problems.itinerary.paths.path_table import OutOfTime
from maneuver.problems.itinerary.paths.prepared import prepare
from maneuver.problems.itinerary.paths.reduction import expand_order, terminal_nodes
from maneuver.problems.itinerary.paths.shortest_paths import (
    ShortestPaths,
    shortest_path_problem,
)
from maneuver.problems.itinerary.paths.terminal_paths import TerminalPaths

N = 300
#: Enough terminals for both prunings of an undirected graph (``worth_pruning``).
TERMINALS = pruning.REPRUNE_ROWS + pruning.PRUNE_MIN_ROWS + 20
WEIGHTS = ("ties", "zeros", "integers", "floats", "decimals")


#: Every test starts and ends with empty shortest-path caches (conftest.py).
pytestmark = pytest.mark.usefixtures("fresh_path_caches")


def draw_weights(rng: np.random.Generator, kind: str, size: int) -> np.ndarray:
    """``ties``: 1..5 (most shortest paths tie); ``zeros``: the same with 5 % zeros;
    ``integers``: 1..100; ``floats``: continuous; ``decimals``: rounded to one decimal
    (ties and rounding)."""
    if kind in ("ties", "zeros"):
        weights = rng.integers(1, 6, size).astype(float)
        if kind == "zeros":
            weights[rng.random(size) < 0.05] = 0.0
        return weights
    if kind == "integers":
        return rng.integers(1, 101, size).astype(float)
    if kind == "floats":
        return rng.uniform(0.01, 10.0, size)
    return np.round(rng.uniform(0.1, 10.0, size), 1)


def dense_graph(seed: int, kind: str, directed: bool, n: int = N, p: float = 0.3) -> Graph:
    """A connected G(n, p) (a Hamiltonian cycle under it) with ``kind`` weights."""
    rng = np.random.default_rng(seed)
    order = rng.permutation(n)
    tails, heads = [order], [np.roll(order, -1)]
    pairs = np.array([(a, b) for a in range(n) for b in range(n) if a != b])
    chosen = pairs[rng.random(len(pairs)) < (p if directed else p / 2)]
    tails.append(chosen[:, 0])
    heads.append(chosen[:, 1])
    tails, heads = np.concatenate(tails), np.concatenate(heads)
    return Graph.from_arrays(range(n), tails, heads, draw_weights(rng, kind, tails.size),
                             directed=directed)


def arc_weights(graph: Graph) -> dict[tuple[int, int], float]:
    arcs = {(int(t), int(h)): float(w) for t, h, w in
            zip(graph.edge_tails, graph.edge_heads, graph.edge_weights, strict=True)}
    if not graph.directed:
        arcs.update({(h, t): w for (t, h), w in list(arcs.items())})
    return arcs


def terminals_of(graph: Graph, seed: int, count: int = TERMINALS) -> list[int]:
    return np.random.default_rng(seed + 1000).choice(graph.n, count, replace=False).tolist()


def plain_costs(graph: Graph, terminals: list[int]) -> np.ndarray:
    """Terminal costs from scipy's Dijkstra on the whole graph."""
    return dijkstra(graph.adjacency_matrix(), directed=True, indices=terminals)[:, terminals]


def check_walk(arcs: dict[tuple[int, int], float], walk: list[int], expected: float) -> None:
    """Every step is an arc of the graph and the steps sum, in order, to ``expected``."""
    total = 0.0
    for a, b in itertools.pairwise(walk):
        assert (a, b) in arcs, f"the walk steps from {a} to {b} without an arc"
        total += arcs[(a, b)]
    assert total == expected


@pytest.mark.parametrize("directed", [False, True])
@pytest.mark.parametrize("kind", WEIGHTS)
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_pruned_rows_give_the_plain_terminal_costs_and_real_walks(seed, kind, directed):
    graph = dense_graph(seed, kind, directed)
    terminals = terminals_of(graph, seed)
    table = TerminalPaths(graph)
    table.compute(terminals)
    assert table.pruned and table.kept_arcs < 0.7 * graph.out_indices.size
    assert table.prunings == (1 if directed else 2)
    costs = table.costs(terminals, terminals)
    assert np.array_equal(costs, plain_costs(graph, terminals))
    arcs = arc_weights(graph)
    for a, b in itertools.permutations(terminals[:12], 2):
        check_walk(arcs, table.path(a, b), costs[terminals.index(a), terminals.index(b)])
    # a source read after the pruning runs on the smaller graph too
    other = next(v for v in range(graph.n) if v not in terminals)
    runs = table.runs
    assert np.array_equal(table.row(other)[0],
                          dijkstra(graph.adjacency_matrix(), directed=True, indices=other))
    assert table.runs == runs + 1 and table.pruned


@pytest.mark.parametrize("all_pairs", [False, True])
@pytest.mark.parametrize("directed", [False, True])
@pytest.mark.parametrize("kind", ["ties", "decimals"])
def test_the_preparation_expands_every_order_into_a_walk_of_its_cost(kind, directed,
                                                                      all_pairs):
    graph = dense_graph(7, kind, directed)
    nodes = terminals_of(graph, 7)
    mission = Mission.create(graph, nodes[0], nodes[1], nodes[2:])
    # no time limit: all pairs; with one, the pruned terminal rows alone
    prepared = prepare(mission, None if all_pairs else Budget(time_limit=600).start())
    if all_pairs:
        assert isinstance(prepared.paths, ShortestPaths)
    else:
        assert isinstance(prepared.paths, TerminalPaths) and prepared.paths.pruned
    terminals = terminal_nodes(mission).tolist()
    assert np.array_equal(prepared.costs, plain_costs(graph, terminals))
    assert prepared.infeasible_reason is None
    k = len(terminals) - 2
    arcs = arc_weights(graph)
    for order in (list(range(1, k + 1)),
                  np.random.default_rng(8).permutation(np.arange(1, k + 1)).tolist()):
        walk = expand_order(mission, prepared.paths, order)
        sequence = [0, *order, k + 1]
        expected = 0.0
        for a, b in itertools.pairwise(sequence):
            expected += prepared.costs[a, b]
        assert walk[0] == mission.start_index and walk[-1] == mission.dest_index
        total = 0.0
        for a, b in itertools.pairwise(walk):
            assert (a, b) in arcs
            total += arcs[(a, b)]
        # legs are summed separately: each leg's walk costs its entry exactly
        assert total == pytest.approx(expected, rel=1e-12, abs=0.0)
        for a, b in itertools.pairwise(sequence):
            leg = prepared.paths.path(terminals[a], terminals[b])
            check_walk(arcs, leg, prepared.costs[a, b])


def arcs_of(indptr: np.ndarray, indices: np.ndarray) -> list[tuple[int, int]]:
    """``(tail, head)`` of every stored entry, explicit zeros included."""
    tails = np.repeat(np.arange(indptr.size - 1), np.diff(indptr))
    return list(zip(tails.tolist(), np.asarray(indices).tolist(), strict=True))


@pytest.mark.parametrize("directed", [False, True])
@pytest.mark.parametrize("kind", ["ties", "zeros", "integers"])
def test_only_arcs_on_no_shortest_path_are_dropped(kind, directed):
    graph = dense_graph(4, kind, directed)
    matrix = graph.adjacency_matrix()
    dist = dijkstra(matrix, directed=True)
    back = dijkstra(matrix.T.tocsr(), directed=True, indices=range(pruning.PRUNE_SOURCES))
    out_of = list(dist[:pruning.PRUNE_SOURCES])
    kept = pruning.prune(graph, list(back) if directed else out_of, out_of)
    pruned = kept.matrix()
    assert kept.count == pruned.indices.size < graph.out_indices.size
    present = set(arcs_of(pruned.indptr, pruned.indices))
    weights = dict(zip(arcs_of(graph.out_indptr, graph.out_indices),
                       graph.out_weights.tolist(), strict=True))
    assert present <= set(weights)
    for (t, h), w in weights.items():
        if w == dist[t, h]:  # on a shortest path (its own): never dropped
            assert (t, h) in present, (t, h, w)
    if not directed:
        assert present == {(h, t) for t, h in present}
    assert np.array_equal(dijkstra(pruned, directed=True), dist)


def geometric_graph(seed: int, n: int = 40) -> Graph:
    """Points in a square, half of the pairs linked, Euclidean weights to one decimal:
    many walks tie with an arc up to the last bit."""
    rng = np.random.default_rng(seed)
    points = rng.random((n, 2)) * 10
    tails, heads = np.triu_indices(n, 1)
    keep = rng.random(tails.size) < 0.5
    tails, heads = tails[keep], heads[keep]
    weights = np.round(np.hypot(*(points[tails] - points[heads]).T), 1)
    return Graph.from_arrays(range(n), tails, heads, weights)


def test_the_rounding_margin_keeps_float_distances_exact(monkeypatch):
    graph = geometric_graph(68)
    dist = dijkstra(graph.adjacency_matrix(), directed=True)
    rows = list(dist[:4])
    exact = pruning.prune(graph, rows, rows).matrix()
    assert np.array_equal(dijkstra(exact, directed=True), dist)
    with monkeypatch.context() as patched:  # a plain strict comparison, no margin
        patched.setattr(pruning, "rounding_margin", lambda n: 0.0)
        plain = pruning.prune(graph, rows, rows).matrix()
    assert not np.array_equal(dijkstra(plain, directed=True), dist)  # the case is sensitive
    assert plain.nnz < exact.nnz


@pytest.mark.parametrize(("count", "limit"), [(TERMINALS, None), (8, 600.0)])
def test_a_dense_small_graph_gets_its_all_pairs_through_the_pruned_rows(count, limit,
                                                                        monkeypatch):
    """Without a time limit, or with few terminals and room in the budget, the rest of
    the all-pairs rows run through the table: pruned once enough are left."""
    graph = dense_graph(5, "ties", directed=False)
    nodes = terminals_of(graph, 5, count)
    mission = Mission.create(graph, nodes[0], nodes[1], nodes[2:])
    tables = []
    original = mission_paths_module._complete

    def complete(table, *args):
        tables.append(table)
        return original(table, *args)

    monkeypatch.setattr(mission_paths_module, "_complete", complete)
    deadline = None if limit is None else Budget(time_limit=limit).start()
    table = mission_paths(mission, deadline)
    assert isinstance(table, ShortestPaths)
    assert sp_module.cached_shortest_paths(graph) is table
    assert len(tables) == 1 and tables[0].pruned
    assert np.array_equal(table.dist, dijkstra(graph.adjacency_matrix(), directed=True))
    assert shortest_path_problem(graph, table.dist, table.pred) is None


def test_a_mission_with_pruned_rows_keeps_them_under_a_time_limit():
    graph = dense_graph(5, "integers", directed=False)
    nodes = terminals_of(graph, 5)
    mission = Mission.create(graph, nodes[0], nodes[1], nodes[2:])
    table = mission_paths(mission, Budget(time_limit=600).start())
    assert isinstance(table, TerminalPaths) and table.pruned
    assert sp_module.cached_shortest_paths(graph) is None
    assert set(table.sources) == set(nodes)


def test_the_next_table_prunes_from_memoized_rows():
    graph = dense_graph(6, "integers", directed=False)
    terminals = terminals_of(graph, 6, pruning.PRUNE_SOURCES)
    TerminalPaths(graph).compute(terminals)
    again = TerminalPaths(graph)
    again.compute([*terminals, *range(graph.n)])
    # the memoized rows gave the bound: no row ran on the whole graph
    assert again.pruned and again.runs == graph.n - len(terminals)
    assert again.run_seconds > 0
    costs = again.costs(range(graph.n), terminals)
    assert np.array_equal(costs, dijkstra(graph.adjacency_matrix(), directed=True)[:, terminals])


def test_directed_pruning_keeps_the_backward_rows_for_the_distances_to_terminals():
    graph = dense_graph(9, "integers", directed=True)
    terminals = terminals_of(graph, 9)
    table = TerminalPaths(graph)
    table.compute(terminals)
    assert table.pruned
    runs = table.runs
    to = table.distances_to(terminals[:pruning.PRUNE_SOURCES])
    assert table.runs == runs  # run for the pruning already
    reverse = dijkstra(graph.adjacency_matrix().T.tocsr(), directed=True,
                       indices=terminals[:40])
    assert np.array_equal(table.distances_to(terminals[:40]), reverse.T)
    assert to.shape == (graph.n, pruning.PRUNE_SOURCES)


def test_the_deadline_still_stops_between_two_batches():
    graph = dense_graph(10, "integers", directed=False)
    with pytest.raises(OutOfTime):
        TerminalPaths(graph).compute(terminals_of(graph, 10), Budget(time_limit=1e-9).start())


def test_sparse_graphs_and_few_rows_are_not_pruned():
    cycle = np.arange(400)
    sparse = Graph.from_arrays(range(400), cycle, np.roll(cycle, -1),
                               np.random.default_rng(0).integers(1, 100, 400).astype(float))
    table = TerminalPaths(sparse)
    table.compute(range(200))
    assert table.kept_arcs is None and not table.pruned
    dense = dense_graph(11, "integers", directed=False)
    few = TerminalPaths(dense)
    few.compute(range(pruning.PRUNE_SOURCES + pruning.PRUNE_MIN_ROWS - 1))
    assert few.kept_arcs is None and not few.pruned
