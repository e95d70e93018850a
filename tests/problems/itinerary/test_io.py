"""Graph, instance and mission files: round trips and errors that name file, field, value."""

from __future__ import annotations

import json

import networkx as nx
import numpy as np
import pytest

from maneuver.errors import InputError
from maneuver.problems.itinerary.formats.io import (
    mission_from_dict,
    mission_to_dict,
    read_graph,
    read_instance,
    read_mission,
    write_graph,
    write_instance,
    write_mission,
)
from maneuver.problems.itinerary.generators import terrain_graph
from maneuver.problems.itinerary.model import Graph, Mission


def mixed_graph(directed: bool = False) -> Graph:
    return Graph.from_edges(
        [0, "b", 2, "d", "lonely"],
        [(0, "b", 1.5), ("b", 2, 0), (2, "d", 7), ("d", 0, 12.25)],
        directed=directed, positions=np.arange(10.0).reshape(5, 2))


def same_graph(one: Graph, two: Graph) -> bool:
    return (one.fingerprint() == two.fingerprint() and one.node_ids == two.node_ids
            and [type(v) for v in one.node_ids] == [type(v) for v in two.node_ids])


@pytest.mark.parametrize("suffix", [".json", ".graphml", ".edgelist", ".txt", ".csv"])
@pytest.mark.parametrize("directed", [False, True])
def test_graph_round_trip(tmp_path, suffix, directed):
    graph = mixed_graph(directed)
    path = tmp_path / f"g{suffix}"
    write_graph(graph, path)
    back = read_graph(path, directed=True if directed and suffix not in (".json", ".graphml")
                      else None)
    assert same_graph(graph, back)
    if suffix in (".json", ".graphml"):
        assert back.positions.tolist() == graph.positions.tolist()


def test_terrain_round_trip_keeps_positions(tmp_path):
    graph = terrain_graph(25, seed=1)
    for suffix in (".json", ".graphml"):
        write_graph(graph, tmp_path / f"t{suffix}")
        back = read_graph(tmp_path / f"t{suffix}")
        assert same_graph(graph, back)
        assert np.allclose(back.positions, graph.positions)


def test_json_accepts_links_key_and_networkx_output(tmp_path):
    source = nx.path_graph(4)
    nx.set_edge_attributes(source, 2, "weight")
    data = nx.node_link_data(source, edges="links")
    path = tmp_path / "links.json"
    path.write_text(json.dumps(data))
    graph = read_graph(path)
    assert graph.node_ids == (0, 1, 2, 3) and graph.edge_weights.tolist() == [2.0] * 3
    # and our output is readable by networkx
    write_graph(graph, tmp_path / "ours.json")
    again = nx.node_link_graph(json.loads((tmp_path / "ours.json").read_text()), edges="edges")
    assert sorted(again.edges(data="weight")) == [(0, 1, 2), (1, 2, 2), (2, 3, 2)]


def test_directed_override(tmp_path):
    path = tmp_path / "d.json"
    write_graph(Graph.from_edges([0, 1], [(0, 1, 3), (1, 0, 2)], directed=True), path)
    assert read_graph(path).directed
    undirected = read_graph(path, directed=False)
    assert not undirected.directed and undirected.edge_weights.tolist() == [2.0]
    write_graph(Graph.from_edges([0, 1], [(0, 1, 3)]), path)
    both = read_graph(path, directed=True)
    assert both.directed and both.m == 2


def test_edge_list_parsing(tmp_path):
    path = tmp_path / "g.txt"
    path.write_text("# a comment\n\n1 2 3.5  # trailing\nx\t1 0\n  7 , y , 1e1\n-3 x 1\n")
    graph = read_graph(path)
    assert graph.node_ids == (1, 2, "x", 7, "y", -3)
    assert not graph.directed
    assert graph.m == 4 and sorted(graph.edge_weights.tolist()) == [0.0, 1.0, 3.5, 10.0]


@pytest.mark.parametrize(("text", "line", "value"), [
    ("1 2 3\n1 2\n", 2, "1 2"),
    ("1 2 3\n\n1 2 3 4\n", 3, "1 2 3 4"),
    ("1 2 abc\n", 1, "abc"),
    ("1 2 -1\n", 1, "-1"),
    ("1 2 nan\n", 1, "nan"),
    ("1 2 inf\n", 1, "inf"),
    ("1,,3\n", 1, "1,,3"),
])
def test_edge_list_errors_name_file_line_value(tmp_path, text, line, value):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        read_graph(path)
    message = str(info.value)
    assert str(path) in message and f"line {line}" in message and repr(value) in message


def test_edge_list_refuses_ids_it_cannot_write(tmp_path):
    for node in ("7", "a b", "x#y"):
        graph = Graph.from_edges([node, "z"], [(node, "z", 1)])
        with pytest.raises(InputError, match="edge list"):
            write_graph(graph, tmp_path / "g.txt")


def test_unknown_extension(tmp_path):
    with pytest.raises(InputError, match="unknown graph file extension") as info:
        read_graph(tmp_path / "g.yaml")
    assert str(tmp_path / "g.yaml") in str(info.value)
    with pytest.raises(InputError):
        write_graph(mixed_graph(), tmp_path / "g")


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        read_graph(tmp_path / "absent.json")
    with pytest.raises(InputError, match="file not found"):
        read_graph(tmp_path / "absent.graphml")


@pytest.mark.parametrize(("data", "field", "value"), [
    ({"nodes": [{"id": 0}]}, "edges", None),
    ({"edges": []}, "nodes", None),
    ({"nodes": {"id": 0}, "edges": []}, "nodes", {"id": 0}),
    ({"nodes": [{"id": 0}], "edges": [], "links": []}, "edges", None),
    ({"nodes": [{"name": 0}], "edges": []}, "nodes[0]", {"name": 0}),
    ({"nodes": [{"id": 1.5}], "edges": []}, "nodes[0].id", 1.5),
    ({"nodes": [{"id": 0}, {"id": 1}], "edges": [{"source": 0, "target": 1}]}, "edges[0]",
     None),
    ({"nodes": [{"id": 0}, {"id": 1}], "edges": [{"source": 0, "target": 1, "weight": "2"}]},
     "edges[0].weight", "2"),
    ({"nodes": [{"id": 0}, {"id": 1}], "edges": [{"source": 0, "target": 1, "weight": -2}]},
     "edges[0].weight", -2),
    ({"nodes": [{"id": 0}, {"id": 1}], "edges": [{"source": 0, "target": 9, "weight": 2}]},
     "edges[0].target", 9),
    ({"nodes": [{"id": 0}, {"id": 1}], "edges": [{"source": "0", "target": 1, "weight": 2}]},
     "edges[0].source", "0"),
    ({"nodes": [{"id": 0}, {"id": 0}], "edges": []}, "nodes", 0),
    ({"directed": "yes", "nodes": [], "edges": []}, "directed", "yes"),
    ({"nodes": [{"id": 0, "pos": [1]}], "edges": []}, "nodes[0].pos", [1]),
    ({"nodes": [{"id": 0, "pos": [1, 2]}, {"id": 1}], "edges": []}, "nodes", 1),
    ([1, 2], None, [1, 2]),
])
def test_node_link_errors(tmp_path, data, field, value):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError) as info:
        read_graph(path)
    assert info.value.source == str(path) and str(path) in str(info.value)
    assert info.value.field == field
    assert info.value.value == value
    if field:
        assert f"field '{field}'" in str(info.value)


MALFORMED_JSON = [
    ('{"nodes": [\n  {"id": 0,}\n]}', "line 2, column"),
    ('{"nodes": [], "edges": [], "nodes": []}', "duplicate key 'nodes'"),
    ('{"nodes": [{"id": 0, "pos": [NaN, 1]}], "edges": []}', "NaN"),
    ("", "line 1, column 1"),
]
BAD_GRAPHML = [
    ("<graphml><graph", "bad GraphML"),
    ("not xml at all", "bad GraphML"),
    ('<?xml version="1.0"?><graphml xmlns="http://graphml.graphdrawing.org/xmlns">'
     '<graph edgedefault="undirected"><node id="a"/><node id="b"/>'
     '<edge source="a" target="b"/></graph></graphml>', "'weight'"),
    ('<?xml version="1.0"?><graphml xmlns="http://graphml.graphdrawing.org/xmlns">'
     '<key id="w" for="edge" attr.name="weight" attr.type="string"/>'
     '<graph edgedefault="undirected"><node id="a"/><node id="b"/>'
     '<edge source="a" target="b"><data key="w">heavy</data></edge></graph></graphml>',
     "'heavy'"),
    ('<?xml version="1.0"?><graphml xmlns="http://graphml.graphdrawing.org/xmlns">'
     '<key id="w" for="edge" attr.name="weight" attr.type="double"/>'
     '<graph edgedefault="undirected"><node id="a"/><node id="b"/>'
     '<edge source="a" target="b"><data key="w">heavy</data></edge></graph></graphml>',
     "bad GraphML"),
]


@pytest.mark.parametrize(("name", "text", "fragment"),
                         [("bad.json", *case) for case in MALFORMED_JSON]
                         + [("bad.graphml", *case) for case in BAD_GRAPHML])
def test_bad_graph_file_names_the_file_and_the_fault(tmp_path, name, text, fragment):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(InputError) as info:
        read_graph(path)
    assert str(path) in str(info.value) and fragment in str(info.value)


def test_mission_file_read_as_graph_gets_a_hint(tmp_path):
    write_mission(Mission.create(mixed_graph(), 0, "d", []), tmp_path / "m.json")
    with pytest.raises(InputError, match="read_mission"):
        read_graph(tmp_path / "m.json")


def test_not_utf8(tmp_path):
    path = tmp_path / "bad.json"
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(InputError, match="UTF-8"):
        read_graph(path)


def test_foreign_graphml_with_string_ids(tmp_path):
    source = nx.DiGraph()
    source.add_edge("n0", "n1", weight=2.0)
    source.add_edge("n1", "n2", weight=0.5)
    nx.write_graphml(source, tmp_path / "f.graphml")
    graph = read_graph(tmp_path / "f.graphml")
    assert graph.directed and graph.node_ids == ("n0", "n1", "n2")
    assert graph.positions is None


# -- instances and missions ---------------------------------------------------------------

def test_instance_round_trip(tmp_path):
    graph = mixed_graph()
    mission = Mission.create(graph, 0, "d", ["b", 2], name="patrol")
    write_instance(mission, tmp_path / "i.json")
    assert json.loads((tmp_path / "i.json").read_text()) == {
        "name": "patrol", "start": 0, "dest": "d", "mandatory": ["b", 2]}
    back = read_instance(tmp_path / "i.json", graph)
    assert back == mission and back.name == "patrol"


@pytest.mark.parametrize("directed", [False, True])
def test_mission_round_trip(tmp_path, directed):
    mission = Mission.create(mixed_graph(directed), "b", "b", [0, "lonely"])
    write_mission(mission, tmp_path / "m.json")
    back = read_mission(tmp_path / "m.json")
    assert back == mission
    assert same_graph(back.graph, mission.graph)
    assert back.mandatory == (0, "lonely") and type(back.mandatory[0]) is int
    assert mission_from_dict(mission_to_dict(mission)) == mission


def base_mission() -> dict:
    return mission_to_dict(Mission.create(mixed_graph(), 0, "d", ["b"]))


@pytest.mark.parametrize(("change", "field", "value"), [
    ({"mandatroy": ["b"]}, "mandatroy", None),
    ({"start": None}, "start", None),
    ({"start": 3}, "start", 3),
    ({"start": "0"}, "start", "0"),
    ({"dest": [1]}, "dest", [1]),
    ({"mandatory": "b"}, "mandatory", "b"),
    ({"mandatory": {"b": 1}}, "mandatory", {"b": 1}),
    ({"mandatory": ["b", "b"]}, "mandatory", "b"),
    ({"mandatory": ["zz"]}, "mandatory", "zz"),
    ({"mandatory": [1.0]}, "mandatory", 1.0),
    ({"name": 5}, "name", 5),
    ({"graph": "g.json"}, "graph", "g.json"),
])
def test_mission_errors_name_file_field_value(tmp_path, change, field, value):
    data = {**base_mission(), **change}
    path = tmp_path / "m.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError) as info:
        read_mission(path)
    assert info.value.source == str(path)
    assert info.value.field == field and info.value.value == value
    assert str(path) in str(info.value) and f"'{field}'" in str(info.value)


@pytest.mark.parametrize("missing", ["graph", "start", "dest", "mandatory"])
def test_mission_missing_field(tmp_path, missing):
    data = base_mission()
    del data[missing]
    path = tmp_path / "m.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError, match=f"field '{missing}': missing field"):
        read_mission(path)


def test_mission_graph_errors_are_prefixed(tmp_path):
    data = base_mission()
    data["graph"]["edges"][0]["weight"] = "x"
    path = tmp_path / "m.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError, match=r"field 'graph\.edges\[0\]\.weight'"):
        read_mission(path)


def test_mission_start_hint(tmp_path):
    data = {**base_mission(), "start": "0"}
    with pytest.raises(InputError, match=r"did you mean 0 \(an integer\)"):
        mission_from_dict(data, "m.json")


def test_instance_errors(tmp_path):
    graph = mixed_graph()
    path = tmp_path / "i.json"
    path.write_text(json.dumps({"start": 0, "dest": "d", "mandatory": [], "graph": {}}))
    with pytest.raises(InputError, match="field 'graph': unknown key"):
        read_instance(path, graph)
    path.write_text("[]")
    with pytest.raises(InputError, match="must be a JSON object"):
        read_instance(path, graph)
    path.write_text('{"start": 0, "dest": "d"}')
    with pytest.raises(InputError, match="field 'mandatory': missing field"):
        read_instance(path, graph)
