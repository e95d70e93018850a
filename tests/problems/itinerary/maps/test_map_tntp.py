"""TNTP networks: ChicagoSketch and Anaheim of ../shared/maps, checked against an
independent line-by-line reading, plus small written files for every bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from maneuver.errors import InputError
from maneuver.problems.itinerary.formats.io import read_graph
from maneuver.problems.itinerary.maps import read_map

#: The TNTP networks (academic research only) are not shipped: they lie in the
#: project's shared data folder beside the repository.
MAPS = Path(__file__).resolve().parents[4] / ".." / "shared" / "maps"


def need(path: Path) -> Path:
    if not path.is_file():
        pytest.skip(f"{path.name} (a TNTP network, academic use only, not shipped) is not "
                    f"in {MAPS.resolve()}")
    return path


def links(path: Path) -> list[list[str]]:
    """The link rows, read the simplest way: numeric first field after the metadata."""
    text = path.read_text().split("<END OF METADATA>", 1)[1]
    rows = [line.replace(";", "").split() for line in text.splitlines()]
    return [row for row in rows if row and row[0].isdigit()]


def test_chicago_sketch():
    path = need(MAPS / "ChicagoSketch_net.tntp")
    road = read_map(path)
    rows = links(path)
    graph = road.graph
    assert graph.n == 933 and graph.m == 2950 == len(rows) and graph.directed
    assert road.weight == "length" and road.stats["zones"] == 387
    first = rows[0]
    i, j = graph.index[int(first[0])], graph.index[int(first[1])]
    k = np.flatnonzero((graph.edge_tails == i) & (graph.edge_heads == j))
    assert graph.edge_weights[k].tolist() == [float(first[3])]
    # coordinates from ChicagoSketch_node.tntp: planar (state-plane feet), not lon/lat
    assert graph.positions is not None and not road.geographic
    nodes = {int(r[0]): (float(r[1]), float(r[2])) for r in (
        line.replace(";", "").split() for line in
        (MAPS / "ChicagoSketch_node.tntp").read_text().splitlines()[1:]) if r}
    assert tuple(graph.positions[graph.index[933]]) == nodes[933]
    # <FIRST THRU NODE> is 1 in this file: its 387 zones may be passed through
    assert road.stats["first_thru_node"] == 1 and road.no_through == ()


def test_chicago_free_flow_time_column():
    path = need(MAPS / "ChicagoSketch_net.tntp")
    road = read_map(path, weight="free_flow_time")
    total = sum(float(row[4]) for row in links(path))
    assert road.weight == "free_flow_time"
    assert float(road.graph.edge_weights.sum()) == pytest.approx(total)
    assert read_graph(path, weight="free_flow_time") == road.graph


def test_anaheim_with_geojson_coordinates_and_zone_centroids():
    path = need(MAPS / "Anaheim_net.tntp")
    road = read_map(path)
    graph = road.graph
    assert graph.n == 416 and graph.m == 914 == len(links(path))
    assert road.geographic and "anaheim_nodes.geojson" in road.stats["coordinates"]
    features = json.loads((MAPS / "anaheim_nodes.geojson").read_text())["features"]
    point = {f["properties"]["id"]: f["geometry"]["coordinates"] for f in features}
    for node in (1, 200, 416):
        assert graph.positions[graph.index[node]].tolist() == pytest.approx(point[node])
    assert road.no_through == tuple(range(1, 39))  # <FIRST THRU NODE> 39


NET = """<NUMBER OF ZONES> 1
<NUMBER OF NODES> 3
<FIRST THRU NODE> 2
<NUMBER OF LINKS> {links}
<END OF METADATA>

~\tinit_node\tterm_node\tcapacity\tlength\tfree_flow_time\t;
{rows}"""


def network(tmp_path: Path, rows: list[str], links: int | None = None,
            name: str = "Tiny") -> Path:
    path = tmp_path / f"{name}_net.tntp"
    text = NET.format(links=len(rows) if links is None else links,
                      rows="".join(f"\t{row}\t;\n" for row in rows))
    path.write_text(text)
    return path


GOOD = ["1\t2\t100\t2.5\t1", "2\t3\t100\t1.5\t2", "3\t1\t100\t4\t3"]


def test_a_small_network_without_coordinates(tmp_path):
    road = read_map(network(tmp_path, GOOD))
    assert road.graph.node_ids == (1, 2, 3) and road.graph.positions is None
    assert road.graph.edge_weights.tolist() == [2.5, 1.5, 4.0]
    assert road.no_through == (1,) and not road.geographic


def test_node_file_with_lon_lat_values_is_geographic(tmp_path):
    path = network(tmp_path, GOOD)
    (tmp_path / "tiny_node.tntp").write_text(
        "node\tX\tY\t;\n1\t-96.7\t43.5\t;\n2\t-96.6\t43.5\t;\n3\t-96.6\t43.6\t;\n")
    road = read_map(path)
    assert road.geographic and road.graph.positions[2].tolist() == [-96.6, 43.6]


@pytest.mark.parametrize(("rows", "links", "weight", "fragments"), [
    (["1\t2\t100\t2.5"], None, None, ["line 8", "expected 5 columns", "field 'links'"]),
    (["1\t2\t100\tfar\t1"], None, None, ["line 8", "field 'length'", "'far'"]),
    (["1\t2\t100\t-3\t1"], None, None, ["field 'length'", "'-3'", ">= 0"]),
    (["x\t2\t100\t3\t1"], None, None, ["field 'init_node'", "'x'"]),
    (GOOD, None, "speed", ["field 'weight'", "'speed'", "capacity, length, free_flow_time"]),
    (GOOD, 5, None, ["field '<NUMBER OF LINKS>'", "holds 3 links", "(got 5)"]),
    (["1\t9\t100\t3\t1"], None, None, ["field '<NUMBER OF NODES>'", "node 9"]),
])
def test_bad_tntp_names_file_field_and_value(tmp_path, rows, links, weight, fragments,
                                              assert_refused):
    assert_refused(network(tmp_path, rows, links), weight, fragments)


def test_node_file_missing_a_node_is_refused(tmp_path, refusal):
    path = network(tmp_path, GOOD)
    nodes = tmp_path / "Tiny_node.tntp"
    nodes.write_text("node\tX\tY\t;\n1\t0\t0\t;\n2\t1\t0\t;\n")
    message = refusal(path)
    assert str(nodes) in message and "(got 3)" in message


def test_geojson_without_ids_is_refused(tmp_path, refusal):
    path = network(tmp_path, GOOD)
    nodes = tmp_path / "tiny_nodes.geojson"
    nodes.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": {"type": "Point",
                                                            "coordinates": [0, 0]}}]}))
    message = refusal(path)
    assert str(nodes) in message and "features[0].properties.id" in message


def test_a_node_file_given_as_the_network_is_refused(tmp_path):
    path = tmp_path / "Tiny_node.tntp"
    path.write_text("node\tX\tY\t;\n1\t0\t0\t;\n")
    with pytest.raises(InputError, match=r"_net\.tntp"):
        read_map(path)


def test_a_mission_on_chicago_solves_to_the_brute_force_optimum():
    import itertools

    import networkx as nx

    from maneuver import Budget
    from maneuver.problems.itinerary.model import Mission
    from maneuver.stack import load_stack

    path = need(MAPS / "ChicagoSketch_net.tntp")
    graph = read_map(path).graph
    reference = nx.DiGraph()
    for row in links(path):
        u, v, length = int(row[0]), int(row[1]), float(row[3])
        if not reference.has_edge(u, v) or reference[u][v]["length"] > length:
            reference.add_edge(u, v, length=length)
    start, dest, *mandatory = [400, 700, 450, 600, 800]
    dist = {s: nx.single_source_dijkstra_path_length(reference, s, weight="length")
            for s in [start, *mandatory]}
    expected = min(sum(dist[a][b] for a, b in itertools.pairwise([start, *order, dest]))
                   for order in itertools.permutations(mandatory))
    result = load_stack("itinerary/default").solve(
        Mission.create(graph, start, dest, mandatory), Budget(time_limit=30))
    assert result.status.value == "optimal"
    assert result.objective == pytest.approx(expected, rel=1e-9)


def test_a_header_claiming_millions_of_nodes_sizes_nothing(tmp_path):
    """The graph is the links' nodes: a header's count alone allocates nothing."""
    path = network(tmp_path, GOOD)
    path.write_text(path.read_text().replace("<NUMBER OF NODES> 3",
                                             "<NUMBER OF NODES> 50000000"))
    road = read_map(path)
    assert road.graph.node_ids == (1, 2, 3)
    assert road.stats["nodes_declared"] == 50_000_000
    assert road.stats["nodes_without_links"] == 50_000_000 - 3


def test_declared_nodes_without_links_may_have_coordinates(tmp_path):
    path = network(tmp_path, GOOD)
    path.write_text(path.read_text().replace("<NUMBER OF NODES> 3", "<NUMBER OF NODES> 4"))
    (tmp_path / "Tiny_node.tntp").write_text(
        "node\tX\tY\t;\n1\t0\t0\t;\n2\t1\t0\t;\n3\t1\t1\t;\n4\t2\t2\t;\n")
    road = read_map(path)
    assert road.graph.node_ids == (1, 2, 3) and road.graph.positions.shape == (3, 2)


@pytest.mark.parametrize("nodes", ["0", "3"])
def test_a_network_without_links_is_refused(tmp_path, nodes, assert_refused):
    path = network(tmp_path, [])
    path.write_text(path.read_text().replace("<NUMBER OF NODES> 3",
                                             f"<NUMBER OF NODES> {nodes}"))
    assert_refused(path, None, ["no links", f"<NUMBER OF NODES> {nodes}"])


def test_an_empty_file_is_refused(tmp_path, assert_refused):
    path = tmp_path / "Empty_net.tntp"
    path.write_text("")
    assert_refused(path, None, ["no links"])


@pytest.mark.parametrize(("rows", "fragments"), [
    (["\uff11\t2\t100\t2.5\t1", *GOOD[1:]], ["field 'init_node'", "'\uff11'"]),
    (["1\t2\t100\t\uff12.5\t1", *GOOD[1:]], ["field 'length'", "'\uff12.5'"]),
    (["1\t2\t100\t2_5\t1", *GOOD[1:]], ["field 'length'", "'2_5'"]),
    (["1\t" + "9" * 400 + "\t100\t2.5\t1"], ["field 'term_node'", "from 1 to"]),
])
def test_only_ascii_numbers_are_read(tmp_path, rows, fragments, assert_refused):
    assert_refused(network(tmp_path, rows), None, fragments)


def test_a_huge_node_count_is_refused(tmp_path, assert_refused):
    path = network(tmp_path, GOOD)
    path.write_text(path.read_text().replace("<NUMBER OF NODES> 3",
                                             "<NUMBER OF NODES> " + "9" * 5000))
    assert_refused(path, None, ["field '<NUMBER OF NODES>'", "must be an integer"])


def test_a_geojson_latitude_out_of_range_blames_the_node_file(tmp_path, refusal):
    path = network(tmp_path, GOOD)
    nodes = tmp_path / "tiny_nodes.geojson"
    nodes.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"id": i},
         "geometry": {"type": "Point", "coordinates": [10.0, 148 if i == 2 else 45.0]}}
        for i in (1, 2, 3)]}))
    message = refusal(path)
    assert message.startswith(str(nodes))
    assert "features[1].geometry.coordinates[1]" in message and "(got 148)" in message
