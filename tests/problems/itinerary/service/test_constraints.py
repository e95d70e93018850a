"""Route constraints in service requests: exclusions honoured, crossing limits solved
by a flow stack and refused (400, naming the solver) by one that cannot express them,
TNTP zone centroids kept out of every path."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("fastapi", reason="the serve extra is not installed: pip install "
                                      "'maneuver[serve]'")

from fastapi.testclient import TestClient

from maneuver.problems.itinerary.constraints import RouteConstraints
from maneuver.problems.itinerary.formats.io import read_graph
from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.service.app import create_app
from maneuver.problems.itinerary.service.settings import Settings
from maneuver.stack import load_stack

MAPS = Path(__file__).resolve().parents[4] / ".." / "shared" / "maps"


def _client(paths: tuple[Path, ...], **options: Any) -> TestClient:
    settings = Settings(graphs=paths, **{"pool": "thread", "workers": 1, **options})
    return TestClient(create_app(settings))


def test_exclusions_and_limits_in_a_request(graph_file: Path) -> None:
    graph = read_graph(graph_file)
    ids = graph.node_ids
    free = load_stack("itinerary/default").solve(Mission.create(graph, ids[0], ids[1],
                                                                [ids[5]]))
    inner = [v for v in free.solution["path"][1:-1] if v != ids[5]]
    assert inner, "the free path passes through other nodes"
    body = {"graph": "terrain", "start": ids[0], "dest": ids[1], "mandatory": [ids[5]],
            "excluded_nodes": [inner[0]], "max_crossings": 1}
    stacks = ("itinerary/default", "itinerary/flow", "itinerary/dp")
    with _client((graph_file,), stacks=stacks) as client:
        refused = client.post("/v1/itinerary", json={**body, "stack": "itinerary/dp"})
        assert refused.status_code == 400
        assert refused.json()["field"] == "solver"
        assert "max_crossings" in refused.json()["error"]
        expected = load_stack("itinerary/flow").solve(Mission.create(
            graph, ids[0], ids[1], [ids[5]], constraints=RouteConstraints(
                excluded_nodes=(inner[0],), max_crossings=1)))
        for stack in ("itinerary/flow", "itinerary/default"):
            answer = client.post("/v1/itinerary", json={**body, "stack": stack})
            assert answer.status_code == 200, answer.json()
            path = answer.json()["solution"]["path"]
            assert inner[0] not in path
            assert answer.json()["objective"] == pytest.approx(expected.objective)
        bad = client.post("/v1/itinerary", json={**body, "excluded_nodes": [ids[0]]})
        assert bad.status_code == 400 and bad.json()["field"] == "excluded_nodes"
        shape = client.post("/v1/itinerary", json={**body, "max_crossings": 0})
        assert shape.status_code == 400 and shape.json()["field"] == "max_crossings"


@pytest.mark.skipif(not (MAPS / "Anaheim_net.tntp").is_file(),
                    reason="../shared/maps (TNTP networks) is not beside the repository")
def test_tntp_centroids_are_not_passed_through() -> None:
    with _client((MAPS / "Anaheim_net.tntp",)) as client:
        answer = client.post("/v1/itinerary", json={"start": 1, "dest": 2,
                                                    "mandatory": [100, 200, 300]})
        assert answer.status_code == 200, answer.json()
        path = answer.json()["solution"]["path"]
        assert not set(range(1, 39)) & set(path[1:-1])
