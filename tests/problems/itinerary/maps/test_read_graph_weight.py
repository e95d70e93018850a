"""``read_graph(path, directed, weight)``: the cost attribute of every format."""

from __future__ import annotations

import json

import networkx as nx
import pytest

from maneuver.errors import InputError
from maneuver.problems.itinerary.formats.io import read_graph
from maneuver.problems.itinerary.maps import read_map


def test_node_link_json_with_another_attribute(tmp_path):
    path = tmp_path / "g.json"
    path.write_text(json.dumps({"directed": True, "nodes": [{"id": 1}, {"id": 2}],
                                "edges": [{"source": 1, "target": 2, "weight": 9,
                                           "length": 4.5}]}))
    assert read_graph(path).edge_weights.tolist() == [9.0]
    assert read_graph(path, weight="length").edge_weights.tolist() == [4.5]
    assert read_map(path, weight="length").weight == "length"
    with pytest.raises(InputError) as info:
        read_graph(path, weight="travel_time")
    assert str(path) in str(info.value) and "edges[0].travel_time" in str(info.value)


def test_edge_lists_have_one_cost_column(tmp_path):
    path = tmp_path / "g.edgelist"
    path.write_text("a b 2\n")
    assert read_graph(path, weight="weight").edge_weights.tolist() == [2.0]
    with pytest.raises(InputError, match="one cost column"):
        read_graph(path, weight="length")


def test_graphml_weight_names_an_attribute(tmp_path):
    path = tmp_path / "g.graphml"
    source = nx.Graph()
    source.add_edge("a", "b", weight=1.0, length=7.0)
    nx.write_graphml(source, path)
    assert read_graph(path).edge_weights.tolist() == [1.0]
    assert read_graph(path, weight="length").edge_weights.tolist() == [7.0]
    road = read_map(path, weight="length")
    assert road.stats["format"] == "graphml" and not road.geographic


def test_unknown_extension_lists_the_map_formats(tmp_path):
    with pytest.raises(InputError) as info:
        read_graph(tmp_path / "g.shp")
    assert "_net.tntp" in str(info.value) and ".osm" in str(info.value)
