"""OSMnx GraphML road maps: West Oakland and the Bavarian extract shipped with the
package, checked against networkx's own reading of the same files, plus bad files."""

from __future__ import annotations

import itertools
from pathlib import Path

import networkx as nx
import pytest

from maneuver import Budget
from maneuver.errors import InputError
from maneuver.problems.itinerary.formats.io import read_graph
from maneuver.problems.itinerary.maps import example_map, read_map
from maneuver.problems.itinerary.model import Mission
from maneuver.stack import load_stack

OAKLAND = example_map("west-oakland.graphml")
BAVARIA = example_map("bavaria-extract.graphml")


def reference(path: Path) -> nx.MultiDiGraph:
    """networkx's reading with the OSMnx conventions applied by hand (int ids, floats)."""
    raw = nx.read_graphml(path, force_multigraph=True)
    out = nx.MultiDiGraph()
    for node, data in raw.nodes(data=True):
        out.add_node(int(node), x=float(data["x"]), y=float(data["y"]))
    for u, v, data in raw.edges(data=True):
        out.add_edge(int(u), int(v), length=float(data["length"]))
    return out


def cheapest(ref: nx.MultiDiGraph) -> dict[tuple[int, int], float]:
    best: dict[tuple[int, int], float] = {}
    for u, v, data in ref.edges(data=True):
        best[(u, v)] = min(best.get((u, v), float("inf")), data["length"])
    return best


def test_west_oakland_loads_with_length_and_keeps_the_cheapest_parallel_edge():
    path = OAKLAND
    road = read_map(path)
    ref = reference(path)
    best = cheapest(ref)
    graph = road.graph
    assert road.weight == "length" and "length" in road.stats["weight_default"]
    assert graph.n == 47 == ref.number_of_nodes()
    assert graph.directed
    assert ref.number_of_edges() == 106 == road.stats["edges_in_file"]
    assert graph.m == len(best) == 99
    assert road.stats["parallel_edges_dropped"] == 106 - len(best) == 7
    ids = graph.node_ids
    kept = {(ids[t], ids[h]): w for t, h, w in zip(graph.edge_tails.tolist(),
                                                   graph.edge_heads.tolist(),
                                                   graph.edge_weights.tolist(), strict=True)}
    assert kept == pytest.approx(best)
    # the file has parallel edges of different lengths: keeping any but the cheapest fails
    unequal = [pair for pair in best
               if len({d["length"] for d in ref[pair[0]][pair[1]].values()}) > 1]
    assert unequal
    for u, v in unequal:
        assert kept[(u, v)] == min(d["length"] for d in ref[u][v].values())


def test_osm_ids_are_ints_and_positions_are_lon_lat():
    path = OAKLAND
    road = read_map(path)
    ref = reference(path)
    assert all(isinstance(v, int) for v in road.graph.node_ids)
    assert set(road.graph.node_ids) == set(ref.nodes)
    assert road.geographic
    i = road.graph.index[1556168716]
    assert tuple(road.graph.positions[i]) == (ref.nodes[1556168716]["x"],
                                              ref.nodes[1556168716]["y"])
    assert -123 < road.graph.positions[i][0] < -122 and 37 < road.graph.positions[i][1] < 38


def test_read_graph_gives_the_map_graph():
    path = OAKLAND
    assert read_graph(path) == read_map(path).graph
    assert read_graph(path, weight="length") == read_map(path).graph


def test_undirected_reading_merges_opposite_arcs():
    path = OAKLAND
    road = read_map(path, directed=False)
    ref = reference(path)
    pairs = {frozenset(pair) for pair in cheapest(ref)}
    assert not road.graph.directed and road.graph.m == len(pairs)
    assert road.stats["opposite_arcs_merged"] == len(cheapest(ref)) - len(pairs)


def _brute_force(ref: nx.MultiDiGraph, start: int, dest: int, mandatory: list[int]) -> float:
    dist = {s: nx.single_source_dijkstra_path_length(ref, s, weight="length")
            for s in [start, *mandatory]}
    return min(sum(dist[a][b] for a, b in itertools.pairwise([start, *order, dest]))
               for order in itertools.permutations(mandatory))


@pytest.mark.parametrize("path", [OAKLAND, BAVARIA], ids=["west-oakland", "bavaria"])
def test_a_mission_on_the_map_solves_to_the_brute_force_optimum(path):
    road = read_map(path)
    ref = reference(path)
    component = sorted(max(nx.strongly_connected_components(ref), key=len))
    assert len(component) >= 6
    start, dest, *mandatory = component[:6:]
    mandatory = mandatory[:4]
    mission = Mission.create(road.graph, start, dest, mandatory)
    result = load_stack("itinerary/default").solve(mission, Budget(time_limit=30))
    assert result.status.value == "optimal"
    expected = _brute_force(ref, start, dest, mandatory)
    assert result.objective == pytest.approx(expected, rel=1e-9)
    assert result.solution["path"][0] == start and result.solution["path"][-1] == dest
    assert set(mandatory) <= set(result.solution["path"])


def test_bavaria_extract():
    path = BAVARIA
    road = read_map(path)
    ref = reference(path)
    assert road.graph.n == 21 and road.stats["edges_in_file"] == 40
    assert road.graph.m == len(cheapest(ref))
    assert road.stats["parallel_edges_dropped"] == 40 - len(cheapest(ref))
    assert road.geographic and set(road.graph.node_ids) == set(ref.nodes)


# -- bad files ------------------------------------------------------------------------------

KEYS = """<?xml version='1.0' encoding='utf-8'?>
<graphml xmlns="http://graphml.graphdrawing.org/xmlns">
  <key id="d11" for="edge" attr.name="length" attr.type="string" />
  <key id="d12" for="edge" attr.name="travel_time" attr.type="string" />
  <key id="d13" for="edge" attr.name="highway" attr.type="string" />
  <key id="d5" for="node" attr.name="x" attr.type="string" />
  <key id="d4" for="node" attr.name="y" attr.type="string" />
  <key id="d1" for="graph" attr.name="created_with" attr.type="string" />
  <key id="d2" for="graph" attr.name="crs" attr.type="string" />
  <graph edgedefault="directed">
    <data key="d1">OSMnx 2.1.2</data>
    <data key="d2">epsg:4326</data>
    <node id="11"><data key="d4">37.80</data><data key="d5">-122.30</data></node>
    <node id="12"><data key="d4">37.81</data><data key="d5">-122.30</data></node>
"""


def osmnx_file(tmp_path: Path, edges: str, created_with: bool = True) -> Path:
    text = KEYS + edges + "  </graph>\n</graphml>\n"
    if not created_with:
        text = text.replace("<data key=\"d1\">OSMnx 2.1.2</data>", "")
    path = tmp_path / "bad.graphml"
    path.write_text(text)
    return path


def edge(length: str | None = "5.0", travel: str | None = None, key: int = 0) -> str:
    data = "" if length is None else f'<data key="d11">{length}</data>'
    if travel is not None:
        data += f'<data key="d12">{travel}</data>'
    return f'    <edge source="11" target="12" id="{key}">{data}<data key="d13">x</data></edge>\n'


def test_a_named_weight_attribute_is_used(tmp_path):
    road = read_map(osmnx_file(tmp_path, edge("5.0", "2.5")), weight="travel_time")
    assert road.weight == "travel_time" and road.graph.edge_weights.tolist() == [2.5]


def test_two_parallel_edges_keep_the_cheaper(tmp_path):
    road = read_map(osmnx_file(tmp_path, edge("5.0") + edge("3.0", key=1)))
    assert road.graph.edge_weights.tolist() == [3.0]
    assert road.stats["parallel_edges_dropped"] == 1


@pytest.mark.parametrize(("edges", "weight", "fragments"), [
    (edge("abc"), None, ["field 'length'", "'abc'", "must be a number"]),
    (edge("-4"), None, ["field 'length'", "'-4'", ">= 0"]),
    (edge("nan"), None, ["field 'length'", "'nan'"]),
    (edge("5.0", None), "travel_time", ["field 'travel_time'", "no 'travel_time' attribute",
                                        "length"]),
    (edge(None, "2.0"), None, ["no 'weight' attribute", "travel_time"]),
])
def test_bad_osmnx_values_name_file_field_and_value(tmp_path, edges, weight, fragments,
                                                     assert_refused):
    assert_refused(osmnx_file(tmp_path, edges), weight, fragments)


def test_a_foreign_graphml_without_weight_lists_numeric_attributes(tmp_path, refusal):
    path = tmp_path / "plain.graphml"
    source = nx.DiGraph()
    source.add_edge("a", "b", length=3.0, lanes=2, name="Main")
    nx.write_graphml(source, path)
    assert "numeric edge attributes present: lanes, length" in refusal(path)
    road = read_map(path, weight="length")
    assert road.graph.node_ids == ("a", "b") and road.graph.edge_weights.tolist() == [3.0]


def test_string_lengths_outside_osmnx_files_are_refused(tmp_path):
    path = osmnx_file(tmp_path, edge("5.0"), created_with=False)
    with pytest.raises(InputError, match=r"attr\.type='double'"):
        read_map(path, weight="length")


def test_a_duplicate_node_id_is_refused(tmp_path, assert_refused):
    twice = '    <node id="11"><data key="d4">1.0</data><data key="d5">2.0</data></node>\n'
    assert_refused(osmnx_file(tmp_path, twice + edge()), None,
                   ["field 'node id'", "same id", "(got '11')"])


def test_an_edge_to_an_undeclared_node_is_refused(tmp_path, assert_refused):
    stray = '    <edge source="12" target="99" id="7"><data key="d11">1.0</data></edge>\n'
    assert_refused(osmnx_file(tmp_path, edge() + stray), None,
                   ["edge '7'", "target is not a declared <node>", "(got '99')"])


def test_a_node_without_x_is_named_when_points_are_snapped(tmp_path):
    from maneuver.problems.itinerary.maps.missions import mission_on_map

    path = osmnx_file(tmp_path, edge() + '    <node id="13"><data key="d4">37.8</data></node>'
                      '\n' + '    <edge source="12" target="13" id="1">'
                      '<data key="d11">2.0</data></edge>\n')
    road = read_map(path)
    assert road.graph.positions is None
    assert road.stats["positions_missing"] == "node 13 has no 'x' (1 of 3 nodes lack positions)"
    assert mission_on_map(road, {"start": 11, "dest": 13, "mandatory": []}).dest == 13
    with pytest.raises(InputError, match=r"no node positions \(node 13 has no 'x'"):
        mission_on_map(road, {"start": [-122.3, 37.8], "dest": 13, "mandatory": []}, "m.json")


def test_numeric_attributes_some_edges_lack_are_listed_apart(tmp_path, refusal):
    path = tmp_path / "plain.graphml"
    source = nx.DiGraph()
    source.add_edge("a", "b", length=3.0, lanes=2)
    source.add_edge("b", "c", length=1.0)
    nx.write_graphml(source, path)
    assert "numeric edge attributes present: length; on some edges only: lanes" in refusal(path)


def test_lon_lat_out_of_range_blames_the_map_file(tmp_path, assert_refused):
    path = osmnx_file(tmp_path, edge())
    path.write_text(path.read_text().replace("<data key=\"d4\">37.81</data>",
                                             "<data key=\"d4\">148</data>"))
    assert_refused(path, None, ["node 12", "latitude", "field 'y'", "(got 148.0)"])


def test_non_ascii_digit_ids_stay_strings(tmp_path):
    path = osmnx_file(tmp_path, edge())
    path.write_text(path.read_text().replace('"12"', '"\uff11\uff12"'))
    assert read_map(path).graph.node_ids == (11, "\uff11\uff12")
