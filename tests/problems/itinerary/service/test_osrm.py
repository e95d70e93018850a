"""OSRM's trip query shape: the answer's shape, its agreement with /v1/itinerary, errors."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("fastapi", reason="the serve extra is not installed: pip install "
                                      "'maneuver[serve]'")

from fastapi.testclient import TestClient

from maneuver.problems.itinerary.formats.io import read_graph
from maneuver.problems.itinerary.service.app import create_app
from maneuver.problems.itinerary.service.osrm import encode_polyline
from maneuver.problems.itinerary.service.settings import Settings

TRIP = "/trip/v1/driving/"
FIXED = "source=first&destination=last&roundtrip=false"


@pytest.fixture(scope="module")
def client(graph_file: Path) -> Iterator[TestClient]:
    settings = Settings(graphs=(graph_file,), pool="thread", workers=1, max_mandatory=5)
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def _coordinates(graph_file: Path, nodes: list[int]) -> str:
    positions = read_graph(graph_file).positions
    return ";".join(f"{float(positions[i, 0])!r},{float(positions[i, 1])!r}" for i in nodes)


def test_trip_has_osrm_shape_and_our_optimum(client: TestClient, graph_file: Path) -> None:
    nodes = [0, 5, 9, 14, 1]  # start 0, mandatory 5, 9, 14, destination 1
    answer = client.get(TRIP + _coordinates(graph_file, nodes) + "?" + FIXED
                        + "&geometries=geojson")
    assert answer.status_code == 200, answer.text
    data = answer.json()
    assert data["code"] == "Ok"
    trip = data["trips"][0]
    assert {"distance", "duration", "weight", "weight_name", "legs", "geometry"} <= set(trip)
    reference = client.post("/v1/itinerary", json={"start": 0, "dest": 1,
                                                   "mandatory": [5, 9, 14]}).json()
    assert trip["weight"] == pytest.approx(reference["objective"])
    assert trip["status"] == "optimal"
    assert len(trip["legs"]) == 4
    assert sum(leg["weight"] for leg in trip["legs"]) == pytest.approx(trip["weight"])
    assert trip["geometry"]["type"] == "LineString"
    assert len(trip["geometry"]["coordinates"]) == len(reference["solution"]["path"])
    waypoints = data["waypoints"]
    assert [w["name"] for w in waypoints] == [str(n) for n in nodes]
    visit = [0, *reference["solution"]["order"], 1]
    assert [w["waypoint_index"] for w in waypoints] == [visit.index(n) for n in nodes]
    assert all(w["distance"] == pytest.approx(0.0, abs=1e-6) for w in waypoints)
    assert {w["trips_index"] for w in waypoints} == {0}


def test_trip_default_geometry_is_a_polyline(client: TestClient, graph_file: Path) -> None:
    data = client.get(TRIP + _coordinates(graph_file, [0, 5, 1])).json()
    assert isinstance(data["trips"][0]["geometry"], str)
    none = client.get(TRIP + _coordinates(graph_file, [0, 5, 1]) + "?overview=false").json()
    assert "geometry" not in none["trips"][0]


def test_polyline_encoding_matches_googles_example() -> None:
    points = [(-120.2, 38.5), (-120.95, 40.7), (-126.453, 43.252)]
    assert encode_polyline(points) == "_p~iF~ps|U_ulLnnqC_mqNvxq`@"


def test_points_snapping_to_one_node_are_one_mandatory_node(client: TestClient,
                                                            graph_file: Path) -> None:
    data = client.get(TRIP + _coordinates(graph_file, [0, 5, 5, 1]) + "?" + FIXED).json()
    assert data["code"] == "Ok"
    assert len(data["waypoints"]) == 4
    assert data["waypoints"][1]["waypoint_index"] == data["waypoints"][2]["waypoint_index"]


@pytest.mark.parametrize(("query", "code", "field"), [
    ("roundtrip=true", "NotImplemented", "roundtrip"),
    ("source=any", "NotImplemented", "source"),
    ("destination=any", "NotImplemented", "destination"),
    ("geometries=kml", "InvalidOptions", "geometries"),
    ("steps=true", "NotImplemented", "steps"),
    ("graph=nowhere", "InvalidOptions", "graph"),
])
def test_unsupported_options(client: TestClient, graph_file: Path, query: str, code: str,
                             field: str) -> None:
    answer = client.get(TRIP + _coordinates(graph_file, [0, 1]) + "?" + query)
    assert answer.status_code == 400
    assert answer.json()["code"] == code
    assert answer.json()["field"] == field
    assert answer.json()["message"]


def test_bad_and_too_many_coordinates(client: TestClient, graph_file: Path) -> None:
    bad = client.get(TRIP + "1,2;abc,3").json()
    assert (bad["code"], bad["field"], bad["value"]) == ("InvalidQuery", "coordinates[1]",
                                                         "abc,3")
    one = client.get(TRIP + "1,2").json()
    assert one["code"] == "InvalidQuery" and one["field"] == "coordinates"
    many = client.get(TRIP + _coordinates(graph_file, list(range(8)))).json()
    assert (many["code"], many["value"]) == ("TooBig", 8)


def test_trip_above_ten_points_is_a_proven_optimum(graph_file: Path) -> None:
    """OSRM's trip brute-forces up to 10 points and uses farthest insertion above; ours
    is proven: 14 points (12 mandatory) answered optimal, equal to two other exact
    solvers (branch and bound, the closure MILP)."""
    from maneuver.budget import Budget
    from maneuver.problems.itinerary.model import Mission
    from maneuver.stack import load_stack

    nodes = [0, 3, 5, 7, 9, 11, 14, 17, 20, 23, 26, 29, 33, 1]
    settings = Settings(graphs=(graph_file,), pool="thread", workers=1, max_mandatory=20)
    with TestClient(create_app(settings)) as test_client:
        answer = test_client.get(TRIP + _coordinates(graph_file, nodes) + "?" + FIXED)
    assert answer.status_code == 200, answer.text
    trip = answer.json()["trips"][0]
    assert trip["status"] == "optimal"
    graph = read_graph(graph_file)
    mission = Mission.create(graph, nodes[0], nodes[-1], nodes[1:-1])
    for stack in ("itinerary/bnb", "itinerary/closure_milp"):
        other = load_stack(stack).solve(mission, Budget(time_limit=60))
        assert str(other.status) == "optimal"
        assert trip["weight"] == pytest.approx(other.objective), stack
