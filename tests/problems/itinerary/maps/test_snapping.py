"""Snapping points to nodes: great-circle metres on lon/lat maps, planar otherwise, and
missions whose start, destination and mandatory nodes are given as points."""

from __future__ import annotations

import math

import numpy as np
import pytest

from maneuver.errors import InputError
from maneuver.problems.itinerary.formats.io import instance_from_dict
from maneuver.problems.itinerary.maps import Snapper, example_map, read_map, resolve_points
from maneuver.problems.itinerary.model import Graph


def oakland():
    """The West Oakland map shipped with the package."""
    return read_map(example_map("west-oakland.graphml"))


def haversine(a, b, radius=6_371_008.8):
    lon1, lat1, lon2, lat2 = map(math.radians, (*a, *b))
    h = (math.sin((lat2 - lat1) / 2) ** 2
         + math.cos(lat1) * math.cos(lat2) * math.sin((lon2 - lon1) / 2) ** 2)
    return 2 * radius * math.asin(math.sqrt(h))


def offset(lon, lat, azimuth, metres):
    """The point ``metres`` away on the WGS84 ellipsoid (pyproj), else on the sphere."""
    try:
        import pyproj
    except ImportError:
        north = metres * math.cos(math.radians(azimuth))
        east = metres * math.sin(math.radians(azimuth))
        dlat = math.degrees(north / 6_371_008.8)
        dlon = math.degrees(east / (6_371_008.8 * math.cos(math.radians(lat))))
        return lon + dlon, lat + dlat
    lon2, lat2, _ = pyproj.Geod(ellps="WGS84").fwd(lon, lat, azimuth, metres)
    return lon2, lat2


def test_a_point_on_a_node_snaps_to_it_at_zero_distance():
    road = oakland()
    snapper = Snapper(road.graph, road.geographic)
    for i in (0, 10, 46):
        node = road.graph.node_ids[i]
        snap = snapper.snap(tuple(road.graph.positions[i]))
        assert snap.node == node and snap.index == i and snap.distance == pytest.approx(
            0.0, abs=1e-3)


@pytest.mark.parametrize("azimuth", [0.0, 90.0, 225.0])
def test_an_offset_point_reports_its_distance_in_metres_within_one_percent(azimuth):
    road = oakland()
    graph = road.graph
    snapper = Snapper(graph, road.geographic)
    i = 5
    here = tuple(graph.positions[i])
    nearest_other = min(haversine(here, tuple(p)) for j, p in enumerate(graph.positions)
                        if j != i and tuple(p) != here)
    metres = 0.3 * nearest_other
    assert metres > 5
    point = offset(*here, azimuth, metres)
    snap = snapper.snap(point)
    assert snap.node == graph.node_ids[i]
    assert snap.distance == pytest.approx(metres, rel=0.01)


def test_snap_many_agrees_with_brute_force():
    road = oakland()
    graph = road.graph
    snapper = Snapper(graph, True)
    rng = np.random.default_rng(7)
    lo, hi = graph.positions.min(axis=0), graph.positions.max(axis=0)
    points = lo + rng.random((50, 2)) * (hi - lo)
    snaps = snapper.snap_many(points)
    for point, snap in zip(points, snaps, strict=True):
        distances = [haversine(tuple(point), tuple(p)) for p in graph.positions]
        assert snap.distance == pytest.approx(min(distances), rel=1e-6)
        assert distances[snap.index] == pytest.approx(min(distances), rel=1e-6)


def planar() -> Graph:
    return Graph.from_edges(["a", "b", "c"], [("a", "b", 1.0), ("b", "c", 1.0)],
                            positions=[[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]])


def test_planar_snapping_is_euclidean_in_graph_units():
    snap = Snapper(planar(), geographic=False).snap((12.0, 3.0))
    assert snap.node == "b" and snap.distance == pytest.approx(math.hypot(2, 3))


def test_resolve_points_of_an_instance():
    road = oakland()
    graph = road.graph
    snapper = Snapper(graph, road.geographic)
    p = graph.positions
    ids = graph.node_ids
    data = {"start": list(p[0]), "dest": ids[1], "mandatory": [list(p[2]), ids[3],
                                                                list(p[4])], "name": "x"}
    resolved, report = resolve_points(data, graph, snapper, "inst.json")
    assert resolved == {"start": ids[0], "dest": ids[1], "mandatory": [ids[2], ids[3], ids[4]],
                        "name": "x"}
    assert data["start"] == list(p[0])  # the input is left as it was
    assert report["start"]["node"] == ids[0] and report["start"]["distance_m"] < 1e-3
    assert "dest" not in report
    assert [e["index"] for e in report["mandatory"]] == [0, 2]
    assert [e["node"] for e in report["mandatory"]] == [ids[2], ids[4]]
    mission = instance_from_dict(resolved, graph, "inst.json")
    assert mission.start == ids[0] and mission.mandatory == (ids[2], ids[3], ids[4])


def test_ids_only_need_no_snapper():
    data = {"start": "a", "dest": "c", "mandatory": ["b"]}
    assert resolve_points(data, planar(), None) == (data, {})


def test_two_mandatory_points_on_one_node_are_refused():
    graph = planar()
    data = {"start": "a", "dest": "c", "mandatory": [[9.0, 0.0], [11.0, 0.5]]}
    with pytest.raises(InputError) as info:
        resolve_points(data, graph, Snapper(graph, False), "inst.json")
    message = str(info.value)
    assert "[9.0, 0.0]" in message and "[11.0, 0.5]" in message and "'b'" in message
    assert "inst.json" in message and "mandatory[1]" in message


def test_a_point_on_a_mandatory_id_is_refused():
    graph = planar()
    data = {"start": "a", "dest": "c", "mandatory": ["b", [9.0, 0.0]]}
    with pytest.raises(InputError, match="node 'b' and point"):
        resolve_points(data, graph, Snapper(graph, False), "inst.json")


@pytest.mark.parametrize(("point", "fragment"), [
    ([10.0], "pair"),
    ([10.0, "north"], "numbers"),
    ([True, 1.0], "numbers"),
    ([float("nan"), 1.0], "finite"),
    ([-122.3, 97.0], "latitude"),
    ([190.0, 37.8], "longitude"),
])
def test_bad_points_name_the_field(point, fragment):
    road = oakland()
    snapper = Snapper(road.graph, True)
    data = {"start": road.graph.node_ids[0], "dest": point, "mandatory": []}
    with pytest.raises(InputError) as info:
        resolve_points(data, road.graph, snapper, "inst.json")
    assert fragment in str(info.value) and "field 'dest'" in str(info.value)
    assert "inst.json" in str(info.value)


def test_a_graph_without_positions_cannot_snap():
    graph = Graph.from_edges(["a", "b"], [("a", "b", 1.0)])
    with pytest.raises(InputError, match="no node positions"):
        Snapper(graph, False)
    with pytest.raises(InputError, match="no node positions") as info:
        resolve_points({"start": [0.0, 0.0], "dest": "b", "mandatory": []}, graph, None,
                       "inst.json")
    assert "field 'start'" in str(info.value)
