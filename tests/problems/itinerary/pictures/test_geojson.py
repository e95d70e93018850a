"""The itinerary as GeoJSON (docs/pictures.md): valid RFC 7946 structure, coordinates
equal to the node positions, cumulative costs equal to the graph's arc weights summed
here independently, the terminals' roles and visit ranks, the one-node path as a Point,
and a graph without positions refused."""

from __future__ import annotations

import itertools
import json
import math

import pytest

from maneuver.errors import InputError
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.problems.itinerary.pictures import itinerary_geojson, write_geojson
from maneuver.result import Result

GEOMETRIES = {"Point", "LineString"}


def _position(value) -> None:
    """RFC 7946 §3.1.1: an array of two (or three) numbers."""
    assert isinstance(value, list) and len(value) in (2, 3), value
    for number in value:
        assert isinstance(number, int | float) and not isinstance(number, bool)
        assert math.isfinite(number)


def check_rfc7946(data) -> None:
    """The rules of RFC 7946 this output can break: the collection, each Feature with a
    geometry and properties, Point = one position, LineString = two or more (§3.1.2,
    §3.1.4), and strict JSON (no NaN)."""
    json.dumps(data, allow_nan=False)
    assert data["type"] == "FeatureCollection" and isinstance(data["features"], list)
    for feature in data["features"]:
        assert feature["type"] == "Feature"
        assert isinstance(feature["properties"], dict)
        geometry = feature["geometry"]
        assert geometry["type"] in GEOMETRIES
        if geometry["type"] == "Point":
            _position(geometry["coordinates"])
        else:
            assert len(geometry["coordinates"]) >= 2
            for position in geometry["coordinates"]:
                _position(position)


def arc_weights(graph: Graph) -> dict[tuple, float]:
    """``(u, v) -> weight`` from the canonical edge arrays (both ways when undirected)."""
    ids = graph.node_ids
    arcs = {}
    for t, h, w in zip(graph.edge_tails, graph.edge_heads, graph.edge_weights, strict=True):
        arcs[ids[t], ids[h]] = float(w)
        if not graph.directed:
            arcs[ids[h], ids[t]] = float(w)
    return arcs


def by_role(data, role):
    return [f for f in data["features"] if f["properties"]["role"] == role]


def test_crisis_22_as_geojson(crisis):
    mission, result = crisis
    data = itinerary_geojson(mission, result)
    check_rfc7946(data)
    (line,) = by_role(data, "itinerary")
    assert line["geometry"]["type"] == "LineString"
    props = line["properties"]
    path = result.solution["path"]
    assert props["node_ids"] == path
    pos, index = mission.graph.positions, mission.graph.index
    assert line["geometry"]["coordinates"] == [[float(pos[index[v]][0]), float(pos[index[v]][1])]
                                               for v in path]
    arcs = arc_weights(mission.graph)
    running, expected = 0.0, [0.0]
    for a, b in itertools.pairwise(path):
        running += arcs[a, b]
        expected.append(running)
    assert props["cumulative_cost"] == pytest.approx(expected)
    assert props["cost"] == pytest.approx(result.objective)
    assert props["cumulative_cost"][-1] == pytest.approx(result.objective)
    assert props["status"] == "optimal" and props["order"] == result.solution["order"]
    (start,) = by_role(data, "start")
    (dest,) = by_role(data, "destination")
    assert start["properties"]["node_id"] == mission.start and start["properties"]["visit"] == 0
    k = len(mission.mandatory)
    assert dest["properties"]["node_id"] == mission.dest and dest["properties"]["visit"] == k + 1
    visits = {f["properties"]["node_id"]: f["properties"]["visit"]
              for f in by_role(data, "mandatory")}
    assert visits == {v: i for i, v in enumerate(result.solution["order"], start=1)}
    for feature in by_role(data, "mandatory"):
        v = feature["properties"]["node_id"]
        assert feature["geometry"]["coordinates"] == [float(pos[index[v]][0]),
                                                      float(pos[index[v]][1])]


def test_costs_follow_the_arcs_of_a_directed_graph(make_result):
    graph = Graph.from_edges([0, 1, 2], [(0, 1, 1.0), (1, 0, 5.0), (1, 2, 2.5), (2, 1, 0.5)],
                             directed=True, positions=[(0, 0), (1, 0), (2, 1)])
    mission = Mission.create(graph, 0, 0, [2])
    data = itinerary_geojson(mission, make_result([0, 1, 2, 1, 0], [2], cost=9.0))
    check_rfc7946(data)
    (line,) = by_role(data, "itinerary")
    assert line["properties"]["cumulative_cost"] == [0.0, 1.0, 3.5, 4.0, 9.0]


def test_a_one_node_path_is_a_point(make_grid, make_result):
    mission = Mission.create(make_grid(), 4, 4, [])
    data = itinerary_geojson(mission, make_result([4], [], cost=0.0))
    check_rfc7946(data)
    (line,) = by_role(data, "itinerary")
    assert line["geometry"] == {"type": "Point", "coordinates": [1.0, 1.0]}
    assert line["properties"]["node_ids"] == [4]
    assert line["properties"]["cumulative_cost"] == [0.0]


def test_a_result_without_a_path_has_only_the_terminals(make_grid):
    mission = Mission.create(make_grid(), 0, 8, [4])
    data = itinerary_geojson(mission, Result(status="infeasible", objective=math.inf))
    check_rfc7946(data)
    assert [f["properties"]["role"] for f in data["features"]] == \
        ["start", "mandatory", "destination"]
    assert by_role(data, "mandatory")[0]["properties"]["visit"] is None


def test_a_graph_without_positions_is_refused(make_grid, make_result):
    mission = Mission.create(make_grid(positions=False), 0, 8, [])
    with pytest.raises(InputError, match="positions") as error:
        itinerary_geojson(mission, make_result([0, 1, 2, 5, 8], []))
    assert "\n" not in str(error.value)


def test_a_path_off_the_graph_names_the_step(make_grid, make_result):
    mission = Mission.create(make_grid(), 0, 8, [])
    with pytest.raises(InputError, match=r"res\.json.*solution\.path\[1\].*no edge 1 -> 5"):
        itinerary_geojson(mission, make_result([0, 1, 5, 8], []), source="res.json")
    with pytest.raises(InputError, match=r"solution\.path\[2\].*node 42"):
        itinerary_geojson(mission, make_result([0, 1, 42], []), source="res.json")


def test_write_geojson_writes_the_same_data(crisis, tmp_path):
    mission, result = crisis
    out = tmp_path / "it.geojson"
    write_geojson(mission, result, out)
    assert json.loads(out.read_text(encoding="utf-8")) == itinerary_geojson(mission, result)


def test_exclusions_are_features_of_their_own(tmp_path):
    from maneuver.problems.itinerary.constraints import RouteConstraints
    from maneuver.problems.itinerary.generators import terrain_graph
    from maneuver.stack import load_stack

    graph = terrain_graph(30, seed=1)
    ids = graph.node_ids
    edge = (ids[int(graph.edge_tails[3])], ids[int(graph.edge_heads[3])])
    free = [v for v in ids[4:] if v not in edge]
    mission = Mission.create(graph, ids[0], ids[1], [ids[2]], constraints=RouteConstraints(
        excluded_nodes=(free[0],), excluded_edges=(edge,)))
    result = load_stack("itinerary/dp").solve(mission)
    features = itinerary_geojson(mission, result)["features"]
    excluded = [f for f in features if f["properties"]["role"] == "excluded"]
    assert [f["properties"]["node_id"] for f in excluded] == [free[0]]
    assert excluded[0]["geometry"]["coordinates"] == list(graph.positions[graph.index[free[0]]])
    (line,) = [f for f in features if f["properties"]["role"] == "excluded_edge"]
    assert line["properties"]["node_ids"] == list(edge)
    assert len(line["geometry"]["coordinates"]) == 2
    plain = itinerary_geojson(Mission.create(graph, ids[0], ids[1], [ids[2]]),
                              load_stack("itinerary/dp").solve(
                                  Mission.create(graph, ids[0], ids[1], [ids[2]])))
    assert not [f for f in plain["features"]
                if f["properties"]["role"].startswith("excluded")]
