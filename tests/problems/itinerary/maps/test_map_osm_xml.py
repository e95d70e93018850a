"""OSM XML extracts through OSMnx, compared with the GraphML that OSMnx wrote of the
same extracts (both shipped with the package)."""

from __future__ import annotations

import sys

import pytest

from maneuver.errors import InputError, MissingDependencyError
from maneuver.problems.itinerary.maps import example_map, read_map

PAIRS = [("west-oakland.osm.bz2", "west-oakland.graphml"),
         ("bavaria-extract.osm", "bavaria-extract.graphml")]


@pytest.mark.parametrize(("osm", "graphml"), PAIRS, ids=["west-oakland", "bavaria"])
def test_osm_xml_gives_the_graph_of_the_shipped_graphml(osm, graphml):
    osmnx = pytest.importorskip("osmnx", reason="OSM XML needs osmnx (the 'osm' extra)")
    import networkx as nx

    from_xml = read_map(example_map(osm))
    from_graphml = read_map(example_map(graphml))
    # The GraphML holds OSMnx's largest component; the XML reading keeps every road
    # component (a track cut off by the extract's clipping): the GraphML's nodes are the
    # XML graph's largest component (OSM ids as ints) whatever OSMnx's version.
    ids = from_xml.graph.node_ids
    edges = [(ids[t], ids[h]) for t, h in zip(from_xml.graph.edge_tails.tolist(),
                                              from_xml.graph.edge_heads.tolist(), strict=True)]
    largest = max(nx.weakly_connected_components(nx.DiGraph(edges)), key=len)
    assert largest == set(from_graphml.graph.node_ids)
    assert from_xml.geographic and from_xml.weight == "length"
    assert from_xml.stats["road_components"] >= 1
    # The GraphML was written by OSMnx 2.1.2 from these extracts: with the same OSMnx
    # the edges and lengths agree too (the GraphML stores each length as the repr of
    # its float).  Another OSMnx version may simplify or measure differently, so the
    # edges are compared only under the version that wrote the file.
    if from_graphml.stats["created_with"] != f"OSMnx {osmnx.__version__}":
        return
    a, b = from_xml.graph, from_graphml.graph
    edges_a = {(a.node_ids[t], a.node_ids[h]): w for t, h, w in zip(
        a.edge_tails.tolist(), a.edge_heads.tolist(), a.edge_weights.tolist(), strict=True)
        if a.node_ids[t] in largest}
    edges_b = {(b.node_ids[t], b.node_ids[h]): w for t, h, w in zip(
        b.edge_tails.tolist(), b.edge_heads.tolist(), b.edge_weights.tolist(), strict=True)}
    assert edges_a.keys() == edges_b.keys()
    assert edges_a == pytest.approx(edges_b, rel=1e-9)
    index = {v: i for i, v in enumerate(b.node_ids)}
    for i, node in enumerate(a.node_ids):
        if node not in largest:
            continue
        assert tuple(a.positions[i]) == pytest.approx(tuple(b.positions[index[node]]))


def test_without_osmnx_the_error_names_the_osm_extra(monkeypatch):
    path = example_map("bavaria-extract.osm")
    monkeypatch.setitem(sys.modules, "osmnx", None)  # import osmnx -> ImportError
    with pytest.raises(MissingDependencyError) as info:
        read_map(path)
    message = str(info.value)
    assert "pip install 'maneuver[osm]'" in message and str(path) in message
    assert "\n" not in message


def test_a_broken_extract_is_an_input_error(tmp_path, refusal):
    pytest.importorskip("osmnx", reason="OSM XML needs osmnx (the 'osm' extra)")
    path = tmp_path / "broken.osm"
    path.write_text("<osm version='0.6'><node id='1' lat='48.1' lon='10.0'/>")
    message = refusal(path)
    assert str(path) in message and "bad OSM XML" in message


def test_an_absent_extract_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        read_map(tmp_path / "absent.osm.bz2")
