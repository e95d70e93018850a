"""Graph and Mission: ids, canonical edges, validation and fingerprints (thesis §3.1)."""

from __future__ import annotations

import pickle

import networkx as nx
import numpy as np
import pytest

from maneuver.errors import InputError
from maneuver.problems.itinerary.model import Graph, Mission


def triangle(directed: bool = False) -> Graph:
    return Graph.from_edges(["a", "b", "c"], [("a", "b", 1), ("b", "c", 2.5), ("c", "a", 0)],
                            directed=directed)


def test_node_ids_keep_input_order_and_types():
    graph = Graph.from_edges([3, "x", 1], [(3, "x", 1), ("x", 1, 2)])
    assert graph.node_ids == (3, "x", 1)
    assert graph.index == {3: 0, "x": 1, 1: 2}
    assert graph.n == 3 and len(graph) == 3
    assert 3 in graph and "3" not in graph and True not in graph


def test_nodes_inferred_from_edges_in_order_of_appearance():
    graph = Graph.from_edges(None, [("q", "p", 1), ("p", "r", 1)])
    assert graph.node_ids == ("q", "p", "r")


def test_undirected_arrays_store_each_edge_once_and_arcs_twice():
    graph = triangle()
    assert graph.edge_tails.dtype == np.int64 and graph.edge_weights.dtype == np.float64
    assert graph.m == 3
    assert (graph.edge_tails < graph.edge_heads).all()
    assert graph.arc_tails.size == 6
    arcs = set(zip(graph.arc_tails.tolist(), graph.arc_heads.tolist(), strict=True))
    assert arcs == {(0, 1), (1, 0), (1, 2), (2, 1), (0, 2), (2, 0)}


def test_directed_arcs_are_edges_and_csr_lists_out_neighbours():
    graph = triangle(directed=True)
    assert graph.arc_tails.tolist() == graph.edge_tails.tolist()
    assert graph.out_indptr.tolist() == [0, 1, 2, 3]
    assert graph.neighbours(0).tolist() == [1]
    assert graph.neighbours(2).tolist() == [0]
    assert graph.out_weights[graph.out_indptr[1]] == 2.5


def test_csr_matches_arcs_on_a_random_graph():
    rng = np.random.default_rng(3)
    edges = [(int(a), int(b), float(w)) for a, b, w in
             zip(rng.integers(0, 30, 200), rng.integers(0, 30, 200), rng.random(200), strict=True)]
    graph = Graph.from_edges(range(30), edges, directed=True)
    from_csr = {(i, int(j), float(w)) for i in range(graph.n)
                for j, w in zip(graph.neighbours(i),
                                graph.out_weights[graph.out_indptr[i]:graph.out_indptr[i + 1]],
                                strict=True)}
    from_arcs = set(zip(graph.arc_tails.tolist(), graph.arc_heads.tolist(),
                        graph.arc_weights.tolist(), strict=True))
    assert from_csr == from_arcs


def test_parallel_edges_keep_minimum_and_self_loops_are_dropped():
    graph = Graph.from_edges([0, 1], [(0, 1, 5), (1, 0, 2), (0, 1, 3), (0, 0, 1)])
    assert graph.m == 1 and graph.edge_weights.tolist() == [2.0]
    directed = Graph.from_edges([0, 1], [(0, 1, 5), (1, 0, 2), (0, 1, 3)], directed=True)
    assert sorted(zip(directed.edge_tails.tolist(), directed.edge_weights.tolist(),
                      strict=True)) == [(0, 3.0), (1, 2.0)]


def test_arrays_are_read_only():
    graph = triangle()
    with pytest.raises(ValueError):
        graph.edge_weights[0] = 7


@pytest.mark.parametrize("weight", [-1, float("nan"), float("inf"), "3", True, None, 10**400])
def test_bad_weight_names_edge_and_value(weight):
    with pytest.raises(InputError) as info:
        Graph.from_edges(["a", "b"], [("a", "b", weight)], source="g.json")
    message = str(info.value)
    assert "g.json" in message and "'a'-'b'" in message and "weight" in message
    assert repr(info.value.value) == repr(weight)


def test_unknown_node_in_edge_and_duplicate_node_are_errors():
    with pytest.raises(InputError, match=r"unknown node.*'z'"):
        Graph.from_edges(["a", "b"], [("a", "z", 1)])
    with pytest.raises(InputError, match="duplicate node id"):
        Graph.from_edges(["a", "a"], [])
    with pytest.raises(InputError, match="integer or a string"):
        Graph.from_edges([(0, 1)], [])
    with pytest.raises(InputError, match="triple"):
        Graph.from_edges([0, 1], [(0, 1)])


def test_fingerprint_is_canonical():
    one = Graph.from_edges(["a", "b", "c"], [("a", "b", 1), ("b", "c", 2)])
    two = Graph.from_edges(["a", "b", "c"], [("c", "b", 2), ("b", "a", 1), ("a", "b", 4)])
    assert one.fingerprint() == two.fingerprint() and one == two
    assert len(one.fingerprint()) == 64
    assert hash(one) == hash(two)


@pytest.mark.parametrize("other", [
    Graph.from_edges(["a", "b", "c"], [("a", "b", 1), ("b", "c", 2)], directed=True),
    Graph.from_edges(["b", "a", "c"], [("a", "b", 1), ("b", "c", 2)]),  # node order
    Graph.from_edges(["a", "b", "c"], [("a", "b", 1), ("b", "c", 2.0001)]),
    Graph.from_edges(["a", "b", "c"], [("a", "b", 1), ("a", "c", 2)]),
])
def test_fingerprint_changes_with_direction_order_weights_edges(other):
    base = Graph.from_edges(["a", "b", "c"], [("a", "b", 1), ("b", "c", 2)])
    assert base.fingerprint() != other.fingerprint()


def test_fingerprint_distinguishes_id_types():
    as_int = Graph.from_edges([1, 2], [(1, 2, 1)])
    as_str = Graph.from_edges(["1", "2"], [("1", "2", 1)])
    assert as_int.fingerprint() != as_str.fingerprint()


def test_negative_zero_weight_is_zero():
    plus = Graph.from_edges([0, 1], [(0, 1, 0.0)])
    minus = Graph.from_edges([0, 1], [(0, 1, -0.0)])
    assert plus.fingerprint() == minus.fingerprint()


def test_adjacency_matrix_keeps_zero_weight_edges():
    matrix = triangle().adjacency_matrix()
    assert matrix.shape == (3, 3)
    assert matrix.nnz == 6  # the zero-weight edge c-a is stored explicitly, both ways
    assert matrix[0, 1] == 1 and matrix[1, 2] == 2.5
    binary = triangle().adjacency_matrix(weighted=False).toarray()
    assert binary.tolist() == [[0, 1, 1], [1, 0, 1], [1, 1, 0]]


def test_networkx_round_trip_with_positions():
    source = nx.DiGraph()
    source.add_node("s", pos=(0.0, 1.0))
    source.add_node(7, pos=(2.0, 3.0))
    source.add_edge("s", 7, weight=4)
    graph = Graph.from_networkx(source)
    assert graph.directed and graph.node_ids == ("s", 7)
    assert graph.positions.tolist() == [[0.0, 1.0], [2.0, 3.0]]
    back = graph.to_networkx()
    assert back.is_directed() and back["s"][7]["weight"] == 4.0
    assert back.nodes[7]["pos"] == (2.0, 3.0)
    assert Graph.from_networkx(back) == graph


def test_from_networkx_multigraph_keeps_minimum():
    multi = nx.MultiGraph()
    multi.add_edge(0, 1, weight=5)
    multi.add_edge(0, 1, weight=2)
    assert Graph.from_networkx(multi).edge_weights.tolist() == [2.0]


@pytest.mark.parametrize("attrs", [{}, {"weight": "3"}, {"weight": True},
                                   {"weight": float("nan")}])
def test_from_networkx_bad_or_missing_weight(attrs):
    source = nx.Graph()
    source.add_edge("u", "v", **attrs)
    with pytest.raises(InputError, match=r"'u'-'v'"):
        Graph.from_networkx(source, source="net")


def test_pickle_round_trip():
    graph = Graph.from_edges([0, 1, 2], [(0, 1, 1), (1, 2, 2)], positions=np.zeros((3, 2)))
    clone = pickle.loads(pickle.dumps(graph))
    assert clone == graph and clone.positions.tolist() == graph.positions.tolist()


def test_bad_positions_shape():
    with pytest.raises(InputError, match="positions"):
        Graph.from_edges([0, 1], [(0, 1, 1)], positions=[[0, 0]])


# -- missions -----------------------------------------------------------------------------

def test_mission_indices_and_required():
    graph = Graph.from_edges(["A", "B", "C", "D"], [("A", "B", 1), ("B", "C", 1), ("C", "D", 1)])
    mission = Mission.create(graph, "A", "D", ["C", "A", "B", "D"])
    assert mission.mandatory == ("C", "A", "B", "D")
    assert mission.start_index == 0 and mission.dest_index == 3
    assert mission.mandatory_indices.dtype == np.int64
    assert mission.mandatory_indices.tolist() == [2, 0, 1, 3]
    assert mission.required_indices.tolist() == [2, 1]
    assert mission.k == 2


def test_tour_is_allowed():
    graph = triangle()
    mission = Mission.create(graph, "a", "a", ["b"])
    assert mission.start == mission.dest and mission.required_indices.tolist() == [1]


def test_mission_normalises_numpy_ids():
    graph = Graph.from_edges([0, 1], [(0, 1, 1)])
    mission = Mission.create(graph, np.int64(0), np.int64(1), [np.int64(1)])
    assert type(mission.start) is int and type(mission.mandatory[0]) is int


@pytest.mark.parametrize(("kwargs", "field", "value"), [
    ({"start": "z"}, "start", "z"),
    ({"dest": "q"}, "dest", "q"),
    ({"mandatory": ["b", "nope"]}, "mandatory", "nope"),
    ({"mandatory": ["b", "b"]}, "mandatory", "b"),
    ({"mandatory": "b"}, "mandatory", "b"),
    ({"start": 1.5}, "start", 1.5),
    ({"start": True}, "start", True),
])
def test_mission_errors_name_field_and_value(kwargs, field, value):
    arguments = {"start": "a", "dest": "c", "mandatory": [], **kwargs}
    with pytest.raises(InputError) as info:
        Mission.create(triangle(), source="m.json", **arguments)
    assert info.value.field == field and info.value.value == value
    assert "m.json" in str(info.value) and f"'{field}'" in str(info.value)


def test_id_type_hint():
    graph = Graph.from_edges([3, "x", "7"], [(3, "x", 1), ("x", "7", 1)])
    with pytest.raises(InputError, match=r"did you mean 3 \(an integer\)"):
        Mission.create(graph, "3", "x", [])
    with pytest.raises(InputError, match=r"did you mean '7' \(a string\)"):
        Mission.create(graph, 3, 7, [])
    with pytest.raises(InputError, match="did you mean 'x'"):
        Mission.create(graph, 3, "X", [])


def test_direct_construction_validates_too():
    with pytest.raises(InputError):
        Mission(triangle(), "a", "nowhere", ())


def test_mission_equality_ignores_name():
    graph = triangle()
    assert Mission(graph, "a", "b", ("c",), name="x") == Mission(graph, "a", "b", ("c",))
