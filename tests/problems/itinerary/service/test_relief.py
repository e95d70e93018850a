"""The hillshade of a terrain graph on the service: ``GET /v1/graphs/{name}/relief.png``
and the heights and slopes the operator page colours a walk with."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("fastapi", reason="the serve extra is not installed: pip install "
                                      "'maneuver[serve]'")
pytest.importorskip("rasterio", reason="elevation models need the terrain extra")

from fastapi.testclient import TestClient

from maneuver.cli.main import main
from maneuver.problems.itinerary.maps.examples import example_map
from maneuver.problems.itinerary.service.app import create_app
from maneuver.problems.itinerary.service.graphs import read_served_graph
from maneuver.problems.itinerary.service.settings import Settings

DEM = example_map("fort-worth-dem.tif")  # shipped with the package



@pytest.fixture(scope="module")
def client(graph_file: Path, tmp_path_factory: pytest.TempPathFactory
           ) -> Iterator[TestClient]:
    """A terrain graph imported from the DEM (every 8th cell) beside a road graph."""
    imported = tmp_path_factory.mktemp("relief") / "fort-worth.json"
    assert main(["import", str(DEM), str(imported), "--step", "8"]) == 0
    settings = Settings(graphs=(imported, graph_file), pool="thread", workers=1)
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def test_a_terrain_graph_serves_its_hillshade_as_a_png(client: TestClient) -> None:
    listed = {g["name"]: g for g in client.get("/v1/graphs").json()}
    assert listed["fort-worth"]["terrain"] is True and listed["terrain"]["terrain"] is False
    answer = client.get("/v1/graphs/fort-worth/relief.png")
    assert answer.status_code == 200
    assert answer.headers["content-type"] == "image/png"
    assert answer.content[:8] == b"\x89PNG\r\n\x1a\n"
    west, south, east, north = (float(v) for v in
                                answer.headers["x-relief-bounds"].split(","))
    assert -97.5 < west < -97.45 and -97.2 < east < -97.15 and south < 32.53 < 32.8 < north
    detail = client.get("/v1/graphs/fort-worth").json()
    terrain = detail["terrain_data"]
    assert len(terrain["elevation"]) == len(detail["nodes"])
    assert len(terrain["max_slope"]) == len(detail["edges"]) == len(terrain["gain"])
    assert terrain["relief_bounds"] == pytest.approx([west, south, east, north])


def test_a_road_graph_without_elevations_has_no_relief(client: TestClient) -> None:
    answer = client.get("/v1/graphs/terrain/relief.png")
    assert answer.status_code == 404
    assert set(answer.json()) == {"error", "field", "value"}
    assert "no elevations" in answer.json()["error"]
    assert "terrain_data" not in client.get("/v1/graphs/terrain").json()
    assert client.get("/v1/graphs/nowhere/relief.png").status_code == 404


def test_a_dem_file_is_served_through_read_map_with_its_own_relief() -> None:
    served = read_served_graph(DEM, None)
    assert served.terrain and served.geographic
    assert served.relief.source == "elevation model"
    assert served.relief_png[:8] == b"\x89PNG\r\n\x1a\n"
