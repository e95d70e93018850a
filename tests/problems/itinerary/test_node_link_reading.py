"""Large node-link graphs: the column reading builds the graph the checked, item by item
reading builds, and a fault deep in the edge list is still named by file, field and
value in one line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from maneuver.errors import InputError
from maneuver.problems.itinerary.formats import graph_formats
from maneuver.problems.itinerary.formats.io import mission_from_dict, read_graph
from maneuver.problems.itinerary.model import Graph

NODES = 1000
EDGES = 50_000
#: Where the faults go: edge 40,000 of 50,000, node 900 of 1000.
DEEP_EDGE = 40_000
DEEP_NODE = 900


def node_link(seed: int = 0, *, directed: bool = False, positions: bool = False,
              ids: list[Any] | None = None) -> dict[str, Any]:
    """A random node-link graph of :data:`NODES` nodes and :data:`EDGES` edges with
    integer weights (parallel edges and self loops included, as files have them)."""
    rng = np.random.default_rng(seed)
    ids = list(range(NODES)) if ids is None else ids
    nodes: list[dict[str, Any]] = [{"id": node} for node in ids]
    if positions:
        for item, (x, y) in zip(nodes, rng.uniform(-50, 50, (NODES, 2)).tolist(),
                                strict=True):
            item["pos"] = [x, y]
    ends = rng.integers(0, NODES, (EDGES, 2)).tolist()
    weights = rng.integers(0, 1000, EDGES).tolist()
    edges = [{"source": ids[u], "target": ids[v], "weight": w}
             for (u, v), w in zip(ends, weights, strict=True)]
    return {"directed": directed, "multigraph": False, "graph": {}, "nodes": nodes,
            "edges": edges}


def checked(data: dict[str, Any], directed: bool | None = None,
            source: str | None = None) -> Graph:
    """The same data through the item-by-item reader (the one that names faults)."""
    file_directed = data.get("directed", False)
    key = "links" if "links" in data else "edges"
    return graph_formats._checked_node_link(
        data, source, "", key, file_directed, file_directed if directed is None else directed)


def independent(data: dict[str, Any], directed: bool | None = None) -> Graph:
    """The same data built without the node-link reader, from ``(u, v, weight)`` triples."""
    file_directed = data.get("directed", False)
    target = file_directed if directed is None else directed
    key = "links" if "links" in data else "edges"
    triples = [(e["source"], e["target"], e["weight"]) for e in data[key]]
    if target and not file_directed:
        triples += [(v, u, w) for u, v, w in triples]
    nodes = [item["id"] for item in data["nodes"]]
    positions = [item["pos"] for item in data["nodes"]] if "pos" in data["nodes"][0] else None
    return Graph.from_edges(nodes, triples, directed=target, positions=positions)


def assert_same_graph(one: Graph, two: Graph) -> None:
    assert one.node_ids == two.node_ids
    assert [type(v) for v in one.node_ids] == [type(v) for v in two.node_ids]
    assert one.directed == two.directed
    for name in ("edge_tails", "edge_heads", "edge_weights", "arc_tails", "arc_heads",
                 "arc_weights", "out_indices", "out_weights", "out_indptr"):
        first, second = getattr(one, name), getattr(two, name)
        assert first.dtype == second.dtype and np.array_equal(first, second), name
    if one.positions is None or two.positions is None:
        assert one.positions is None and two.positions is None
    else:
        assert np.array_equal(one.positions, two.positions)
    assert one.fingerprint() == two.fingerprint()


@pytest.fixture(scope="module")
def large() -> dict[str, Any]:
    return node_link()


def written(tmp_path: Path, data: dict[str, Any], name: str = "graph.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def test_a_large_file_reads_as_the_checked_and_the_independent_builds(tmp_path, large):
    graph = read_graph(written(tmp_path, large))
    assert graph.n == NODES and 0 < graph.m <= EDGES
    assert_same_graph(graph, checked(large))
    assert_same_graph(graph, independent(large))


@pytest.mark.parametrize(("file_directed", "directed"),
                         [(False, True), (True, None), (True, False)])
def test_direction_and_its_override_read_alike(file_directed, directed):
    data = node_link(1, directed=file_directed)
    graph = graph_formats.graph_from_node_link(data, directed=directed)
    assert graph.directed == (file_directed if directed is None else directed)
    assert_same_graph(graph, checked(data, directed))
    assert_same_graph(graph, independent(data, directed))


def test_positions_mixed_ids_float_and_huge_integer_weights_read_alike():
    ids: list[Any] = [f"n{i}" if i % 3 else i for i in range(NODES)]
    data = node_link(2, positions=True, ids=ids)
    edges = data.pop("edges")
    edges[0]["weight"] = 0.25
    edges[1]["weight"] = 2 ** 60 + 1     # beyond float precision: rounded as float() does
    edges[2]["weight"] = -0.0
    data["links"] = edges
    graph = graph_formats.graph_from_node_link(data)
    assert graph.positions is not None and graph.positions.shape == (NODES, 2)
    assert_same_graph(graph, checked(data))
    assert_same_graph(graph, independent(data))


def deep_fault(large: dict[str, Any], where: str, key: str, value: Any) -> dict[str, Any]:
    """``large`` with one item changed: ``edges[DEEP_EDGE][key]`` or
    ``nodes[DEEP_NODE][key]`` set to ``value`` (``...`` deletes the key)."""
    items, at = (large["edges"], DEEP_EDGE) if where == "edges" else (large["nodes"],
                                                                      DEEP_NODE)
    item = dict(items[at])
    if value is ...:
        del item[key]
    else:
        item[key] = value
    changed = list(items)
    changed[at] = item
    return {**large, where: changed}


E = f"edges[{DEEP_EDGE}]"
N = f"nodes[{DEEP_NODE}]"
DEEP_FAULTS = [
    # (where, key, value, field named, value shown, words of the message)
    ("edges", "weight", -3, f"{E}.weight", -3, "weight must be a finite number >= 0"),
    ("edges", "weight", "7", f"{E}.weight", "7", "weight must be a finite number >= 0"),
    ("edges", "weight", True, f"{E}.weight", True, "weight must be a finite number >= 0"),
    ("edges", "weight", None, f"{E}.weight", None, "weight must be a finite number >= 0"),
    ("edges", "weight", 10 ** 400, f"{E}.weight", 10 ** 400,
     "weight must be a finite number >= 0"),
    ("edges", "weight", ..., E, None, "missing field 'weight'"),
    ("edges", "target", NODES + 7, f"{E}.target", NODES + 7, "edge names an unknown node"),
    ("edges", "source", "17", f"{E}.source", "17", "edge names an unknown node"),
    ("edges", "source", 1.5, f"{E}.source", 1.5, "a node id must be an integer or a string"),
    ("nodes", "id", False, f"{N}.id", False, "a node id must be an integer or a string"),
    ("nodes", "pos", [1, 2], "nodes", 0, "pos must be given on every node or on none"),
]


@pytest.mark.parametrize(("where", "key", "value", "field", "shown", "words"), DEEP_FAULTS)
def test_a_fault_deep_in_a_large_graph_is_named(large, where, key, value, field, shown,
                                                words):
    data = deep_fault(large, where, key, value)
    with pytest.raises(InputError) as info:
        graph_formats.graph_from_node_link(data, source="big.json")
    error = info.value
    assert (error.source, error.field, error.value) == ("big.json", field, shown)
    text = str(error)
    assert text.startswith(f"big.json: field '{field}': ") and words in text
    assert "\n" not in text


@pytest.mark.parametrize(("key", "value", "field", "words"), [
    ("weight", -3, f"{E}.weight", "(got -3)"),
    ("target", NODES + 7, f"{E}.target", f"(got {NODES + 7})"),
])
def test_a_file_with_a_deep_fault_names_file_field_and_value(tmp_path, large, key, value,
                                                             field, words):
    path = written(tmp_path, deep_fault(large, "edges", key, value), "bad.json")
    with pytest.raises(InputError) as info:
        read_graph(path)
    assert info.value.source == str(path) and info.value.field == field
    assert str(info.value).startswith(f"{path}: field '{field}': ")
    assert words in str(info.value)


def test_an_infinite_weight_written_as_a_huge_exponent_is_named(tmp_path, large):
    text = json.dumps(deep_fault(large, "edges", "weight", 123456789))
    path = tmp_path / "inf.json"
    path.write_text(text.replace("123456789", "1e999"), encoding="utf-8")
    with pytest.raises(InputError) as info:
        read_graph(path)
    assert info.value.field == f"{E}.weight" and info.value.value == float("inf")


def test_a_duplicate_node_id_at_the_end_is_named(large):
    data = {**large, "nodes": [*large["nodes"], {"id": DEEP_NODE}]}
    with pytest.raises(InputError) as info:
        graph_formats.graph_from_node_link(data, source="big.json")
    assert (info.value.field, info.value.value) == ("nodes", DEEP_NODE)
    assert "duplicate node id" in str(info.value)


def test_the_first_fault_the_checked_reader_meets_is_the_one_named(large):
    """An unknown node at edge 10,000 and a bad weight at edge 40,000: every edge's
    fields are checked before any endpoint is looked up, whichever reader runs."""
    data = deep_fault(large, "edges", "weight", -1)
    data["edges"][10_000] = {**data["edges"][10_000], "target": "nowhere"}
    with pytest.raises(InputError) as info:
        graph_formats.graph_from_node_link(data, source="big.json")
    assert info.value.field == f"{E}.weight"


def test_a_mission_file_prefixes_the_deep_field(large):
    data = {"graph": deep_fault(large, "edges", "weight", -2), "start": 0, "dest": 1,
            "mandatory": [2, 3]}
    with pytest.raises(InputError) as info:
        mission_from_dict(data, "mission.json")
    assert info.value.field == f"graph.{E}.weight" and info.value.value == -2


def test_a_parallel_edge_keeps_its_cheapest_weight_on_both_readers():
    data = {"nodes": [{"id": "a"}, {"id": "b"}, {"id": "c"}],
            "edges": [{"source": "a", "target": "b", "weight": 5},
                      {"source": "b", "target": "a", "weight": 2},
                      {"source": "c", "target": "c", "weight": 1},
                      {"source": "b", "target": "c", "weight": 0}]}
    graph = graph_formats.graph_from_node_link(data)
    assert graph.edge_tails.tolist() == [0, 1] and graph.edge_heads.tolist() == [1, 2]
    assert graph.edge_weights.tolist() == [2.0, 0.0]
    assert_same_graph(graph, checked(data))


def test_a_large_graph_keeps_each_pair_once_at_its_cheapest_in_canonical_order(large):
    """Checked against plain Python: sorted ``(tail, head)`` pairs, ``tail < head``, the
    minimum weight of their parallel edges, no self loop; each node's out-neighbours
    sorted."""
    graph = graph_formats.graph_from_node_link(large)
    cheapest: dict[tuple[int, int], float] = {}
    for edge in large["edges"]:  # ids are 0..n-1 here: id and index agree
        u, v = sorted((edge["source"], edge["target"]))
        if u != v:
            cheapest[u, v] = min(cheapest.get((u, v), float("inf")), edge["weight"])
    pairs = sorted(cheapest)
    assert list(zip(graph.edge_tails.tolist(), graph.edge_heads.tolist(), strict=True)) == pairs
    assert graph.edge_weights.tolist() == [cheapest[pair] for pair in pairs]
    for node in (0, NODES // 2, NODES - 1):
        expected = sorted({v for u, v in pairs if u == node} | {u for u, v in pairs if v == node})
        assert graph.neighbours(node).tolist() == expected
