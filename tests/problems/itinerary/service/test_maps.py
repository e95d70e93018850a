"""The service on real maps of ../shared/maps (OSMnx GraphML, TNTP): load, snap, solve."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("fastapi", reason="the serve extra is not installed: pip install "
                                      "'maneuver[serve]'")

from fastapi.testclient import TestClient

from maneuver.budget import Budget
from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.service.app import create_app
from maneuver.problems.itinerary.service.settings import Settings
from maneuver.stack import load_stack

MAPS = Path(__file__).resolve().parents[4] / ".." / "shared" / "maps"
OAKLAND = MAPS / "west-oakland.graphml"
CHICAGO = MAPS / "ChicagoSketch_net.tntp"


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    if not OAKLAND.is_file() or not CHICAGO.is_file():
        pytest.skip(f"the shared maps are absent ({MAPS}): they come with the project's "
                    "shared data folder")
    pytest.importorskip("maneuver.problems.itinerary.maps",
                        reason="maneuver.problems.itinerary.maps is not installed")
    settings = Settings(graphs=(OAKLAND, CHICAGO), pool="thread", workers=1)
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def test_maps_are_listed_with_their_weight(client: TestClient) -> None:
    graphs = {g["name"]: g for g in client.get("/v1/graphs").json()}
    assert graphs["west-oakland"]["nodes"] == 47
    assert graphs["west-oakland"]["geographic"] is True
    assert graphs["west-oakland"]["weight"] == "length"
    assert graphs["ChicagoSketch_net"]["nodes"] == 933


def test_lon_lat_points_snap_and_the_answer_is_the_stacks(client: TestClient) -> None:
    from maneuver.problems.itinerary.maps import read_map

    graph = read_map(OAKLAND).graph
    ids = graph.node_ids
    lon, lat = (float(v) for v in graph.positions[0])
    body = {"graph": "west-oakland", "start": [lon + 0.00002, lat], "dest": ids[5],
            "mandatory": [ids[9], ids[20]]}
    answer = client.post("/v1/itinerary", json=body)
    assert answer.status_code == 200, answer.text
    data = answer.json()
    snap = data["snapping"][0]
    assert snap["field"] == "start" and snap["node"] == ids[0]
    assert 1.0 < snap["distance"] < 2.5  # metres: 0.00002 degrees of longitude at 37.8 N
    expected = load_stack("itinerary/default").solve(
        Mission.create(graph, ids[0], ids[5], [ids[9], ids[20]]), Budget(time_limit=10))
    assert data["objective"] == pytest.approx(expected.objective)
    assert data["solution"]["path"] == expected.solution["path"]


def test_a_tntp_network_is_solved(client: TestClient) -> None:
    detail = client.get("/v1/graphs/ChicagoSketch_net").json()
    ids = [node["id"] for node in detail["nodes"]]
    answer = client.post("/v1/itinerary", json={"graph": "ChicagoSketch_net",
                                                "start": ids[400], "dest": ids[900],
                                                "mandatory": ids[500:506]})
    assert answer.status_code == 200, answer.text
    assert answer.json()["status"] == "optimal"


def test_osrm_trip_on_a_map_reports_metres(client: TestClient) -> None:
    from maneuver.problems.itinerary.maps import read_map

    positions = read_map(OAKLAND).graph.positions
    coordinates = ";".join(f"{float(x)!r},{float(y)!r}" for x, y in positions[[0, 9, 20, 5]])
    data = client.get(f"/trip/v1/driving/{coordinates}?graph=west-oakland").json()
    trip = data["trips"][0]
    assert data["code"] == "Ok" and trip["weight_name"] == "length"
    assert trip["distance"] == pytest.approx(trip["weight"])  # length is in metres
