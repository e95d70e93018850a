"""The HTTP service: endpoints, answers equal to Stack.solve, every refusal, limits."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("fastapi", reason="the serve extra is not installed: pip install "
                                      "'maneuver[serve]'")

from fastapi.testclient import TestClient

from maneuver.budget import Budget
from maneuver.problems.itinerary.formats.io import read_graph
from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.service import worker
from maneuver.problems.itinerary.service.app import create_app
from maneuver.problems.itinerary.service.settings import Settings
from maneuver.stack import load_stack


def _client(graph_file: Path, **options: Any) -> TestClient:
    settings = Settings(graphs=(graph_file,), **{"pool": "thread", "workers": 2, **options})
    return TestClient(create_app(settings))


@pytest.fixture(scope="module")
def client(graph_file: Path) -> Iterator[TestClient]:
    with _client(graph_file, max_time_limit=5.0, stacks=("itinerary/default",
                                                         "itinerary/bnb")) as test_client:
        yield test_client


def _missions(graph_file: Path, count: int, k: int, seed: int) -> list[dict[str, Any]]:
    n = read_graph(graph_file).n
    rng = np.random.default_rng(seed)
    bodies = []
    for _ in range(count):
        nodes = rng.choice(n, size=k + 2, replace=False).tolist()
        bodies.append({"graph": "terrain", "start": nodes[0], "dest": nodes[1],
                       "mandatory": nodes[2:]})
    return bodies


# -- endpoints ----------------------------------------------------------------------------

def test_healthz_graphs_and_stacks(client: TestClient, graph_file: Path) -> None:
    graph = read_graph(graph_file)
    health = client.get("/healthz")
    assert health.status_code == 200 and health.json()["status"] == "ok"
    assert health.json()["pool"] == "thread"
    graphs = client.get("/v1/graphs").json()
    assert [(g["name"], g["nodes"], g["edges"]) for g in graphs] == [("terrain", graph.n,
                                                                       graph.m)]
    stacks = client.get("/v1/stacks").json()
    assert [(s["name"], s["default"]) for s in stacks] == [("itinerary/default", True),
                                                          ("itinerary/bnb", False)]


def test_graph_detail_has_positions_and_edges(client: TestClient, graph_file: Path) -> None:
    graph = read_graph(graph_file)
    detail = client.get("/v1/graphs/terrain").json()
    assert [node["id"] for node in detail["nodes"]] == list(graph.node_ids)
    assert detail["nodes"][3]["x"] == pytest.approx(float(graph.positions[3, 0]))
    assert len(detail["edges"]) == graph.m
    missing = client.get("/v1/graphs/nowhere")
    assert missing.status_code == 404
    assert missing.json()["field"] == "name" and missing.json()["value"] == "nowhere"


def test_unknown_path_is_json_404(client: TestClient) -> None:
    answer = client.get("/v2/whatever")
    assert answer.status_code == 404
    assert answer.json()["value"] == "/v2/whatever"


def test_openapi_docs_are_served(client: TestClient) -> None:
    assert client.get("/docs").status_code == 200
    schema = client.get("/openapi.json").json()
    assert "/v1/itinerary" in schema["paths"]


# -- answers --------------------------------------------------------------------------------

@pytest.mark.parametrize("stack", ["itinerary/default", "itinerary/bnb"])
def test_answers_equal_stack_solve(client: TestClient, graph_file: Path, stack: str) -> None:
    graph = read_graph(graph_file)
    reference = load_stack(stack)
    for body in _missions(graph_file, 5, 6, seed=11):
        answer = client.post("/v1/itinerary", json={**body, "stack": stack})
        assert answer.status_code == 200, answer.text
        data = answer.json()
        expected = reference.solve(Mission.create(graph, body["start"], body["dest"],
                                                  body["mandatory"]), Budget(time_limit=5))
        assert data["status"] == "optimal" == str(expected.status)
        assert data["objective"] == pytest.approx(expected.objective, rel=1e-12)
        assert data["solution"]["path"] == expected.solution["path"]
        assert data["stack"] == stack and data["graph"] == "terrain"
        assert data["snapping"] == []


def test_points_snap_to_the_nearest_node(client: TestClient, graph_file: Path) -> None:
    graph = read_graph(graph_file)
    x, y = (float(v) for v in graph.positions[7])
    answer = client.post("/v1/itinerary", json={"start": [x + 0.5, y], "dest": 1,
                                                "mandatory": [2, [x, y - 0.25]]})
    # both points are at node 7: once as the start, once as a mandatory node (allowed)
    assert answer.status_code == 200, answer.text
    data = answer.json()
    assert data["solution"]["path"][0] == 7
    assert [(s["field"], s["node"]) for s in data["snapping"]] == [("start", 7),
                                                                   ("mandatory[1]", 7)]
    assert data["snapping"][0]["distance"] == pytest.approx(0.5)


def test_a_solve_past_its_budget_answers_feasible(graph_file: Path, tmp_path: Path) -> None:
    from maneuver.problems.itinerary import generators
    from maneuver.problems.itinerary.formats.io import write_graph

    big = tmp_path / "big.json"
    write_graph(generators.terrain_graph(300, seed=5), big)
    with _client(big, stacks=("itinerary/bnb",), max_mandatory=60) as test_client:
        body = _missions(big, 1, 45, seed=2)[0]
        answer = test_client.post("/v1/itinerary", json={**body, "graph": "big",
                                                         "time_limit": 0.05})
        assert answer.status_code == 200
        data = answer.json()
        assert data["status"] == "feasible"
        assert len(data["solution"]["order"]) == 45


# -- refusals ---------------------------------------------------------------------------------

BAD_BODIES = [
    ({"graph": "nowhere", "start": 0, "dest": 1}, "graph", "nowhere"),
    ({"start": 999, "dest": 1}, "start", 999),
    ({"start": 0, "dest": "1"}, "dest", "1"),
    ({"start": True, "dest": 1}, "start", True),
    ({"start": 1.5, "dest": 1}, "start", 1.5),
    ({"start": 0, "dest": 1, "mandatory": [2, 999]}, "mandatory[1]", 999),
    ({"start": 0, "dest": 1, "mandatory": [2, 3, 2]}, "mandatory[2]", 2),
    ({"start": 0, "dest": 1, "mandatory": 2}, "mandatory", 2),
    ({"start": 0, "dest": 1, "mandatory": list(range(2, 28))}, "mandatory", 26),
    ({"start": 0, "dest": 1, "time_limit": "3"}, "time_limit", "3"),
    ({"start": 0, "dest": 1, "time_limit": True}, "time_limit", True),
    ({"start": 0, "dest": 1, "time_limit": 0}, "time_limit", 0),
    ({"start": 0, "dest": 1, "time_limit": 6}, "time_limit", 6),
    ({"start": 0, "dest": 1, "stack": "itinerary/astar"}, "stack", "itinerary/astar"),
    ({"start": 0, "dest": 1, "mandatroy": [2]}, "mandatroy", [2]),
    ({"start": [1.0], "dest": 1}, "start", [1.0]),
    ({"start": ["a", 2], "dest": 1}, "start", ["a", 2]),
    ({"start": 0}, "dest", None),
    ([0, 1], "body", "list"),
]


@pytest.mark.parametrize(("body", "field", "value"), BAD_BODIES)
def test_bad_requests_name_the_field_and_value(client: TestClient, body: Any, field: str,
                                               value: Any) -> None:
    answer = client.post("/v1/itinerary", json=body)
    assert answer.status_code == 400, answer.text
    data = answer.json()
    assert set(data) == {"error", "field", "value"}
    assert data["field"] == field
    assert data["value"] == value
    assert "\n" not in data["error"]


def test_unknown_node_gets_a_hint(client: TestClient) -> None:
    data = client.post("/v1/itinerary", json={"start": "3", "dest": 1}).json()
    assert "did you mean 3 (an integer)" in data["error"]


@pytest.mark.parametrize("raw", [b"{not json", b'{"start": 0, "start": 1, "dest": 2}',
                                 b"\xff\xfe", b'{"start": [NaN, 1], "dest": 0}'])
def test_malformed_bodies(client: TestClient, raw: bytes) -> None:
    answer = client.post("/v1/itinerary", content=raw,
                         headers={"content-type": "application/json"})
    assert answer.status_code == 400
    assert answer.json()["field"] in ("body", "start")


def test_body_over_the_limit_by_content_length(graph_file: Path) -> None:
    with _client(graph_file, max_body_bytes=256) as test_client:
        body = {"start": 0, "dest": 1, "mandatory": [2] * 200}
        answer = test_client.post("/v1/itinerary", json=body)
        assert answer.status_code == 413
        assert answer.json()["field"] == "body"
        assert answer.json()["value"] > 256  # the declared Content-Length
        assert test_client.post("/v1/itinerary", json={"start": 0, "dest": 1}).status_code \
            == 200


def test_body_over_the_limit_when_streamed(graph_file: Path) -> None:
    """No Content-Length (chunked): the streamed size is counted."""
    with _client(graph_file, max_body_bytes=256) as test_client:
        def chunks() -> Iterator[bytes]:
            yield b'{"start": 0, "dest": 1, "mandatory": ['
            for _ in range(100):
                yield b"2, "
            yield b"2]}"

        answer = test_client.post("/v1/itinerary", content=chunks(),
                                  headers={"content-type": "application/json"})
        assert "content-length" not in {k.lower() for k in answer.request.headers}
        assert answer.status_code == 413
        assert answer.json()["value"] == "more than 256 bytes"


# -- failures and overload ------------------------------------------------------------------------

def test_a_crashed_solve_is_a_500_and_the_server_goes_on(graph_file: Path,
                                                          monkeypatch: pytest.MonkeyPatch
                                                          ) -> None:
    real = worker.solve
    calls = []

    def broken_once(job: Any) -> dict[str, Any]:
        calls.append(job)
        if len(calls) == 1:
            raise RuntimeError("a component bug")
        return real(job)

    monkeypatch.setattr(worker, "solve", broken_once)
    with _client(graph_file) as test_client:
        crashed = test_client.post("/v1/itinerary", json={"start": 0, "dest": 1})
        assert crashed.status_code == 500
        assert "RuntimeError: a component bug" in crashed.json()["error"]
        again = test_client.post("/v1/itinerary", json={"start": 0, "dest": 1,
                                                         "mandatory": [2]})
        assert again.status_code == 200 and again.json()["status"] == "optimal"
        assert test_client.get("/healthz").json()["failed"] == 1


def test_overload_is_a_503_at_once(graph_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Solves are held by an event (not by timing): workers + queue in flight, then the
    next request is refused, and the held ones finish once released."""
    release = threading.Event()
    real = worker.solve

    def held(job: Any) -> dict[str, Any]:
        assert release.wait(30), "the test never released the solve"
        return real(job)

    monkeypatch.setattr(worker, "solve", held)
    with _client(graph_file, workers=1, max_queue=1) as test_client:
        service = test_client.app.state.service
        answers: list[int] = []

        def post() -> None:
            answers.append(test_client.post("/v1/itinerary",
                                            json={"start": 0, "dest": 1}).status_code)

        threads = [threading.Thread(target=post) for _ in range(2)]
        for thread in threads:
            thread.start()
        waited = 0.0
        while service.pool.in_flight < 2 and waited < 20:
            time.sleep(0.02)
            waited += 0.02
        assert service.pool.in_flight == 2
        refused = test_client.post("/v1/itinerary", json={"start": 0, "dest": 1})
        assert refused.status_code == 503
        assert refused.headers["retry-after"] == "1"
        assert set(refused.json()) == {"error", "field", "value"}
        assert "in flight" in refused.json()["error"]
        release.set()
        for thread in threads:
            thread.join(30)
        assert answers == [200, 200]
        assert test_client.get("/healthz").json()["refused"] == 1


def test_process_pool_answers_like_the_thread_pool(graph_file: Path) -> None:
    graph = read_graph(graph_file)
    with _client(graph_file, pool="process", workers=1) as test_client:
        assert test_client.get("/healthz").json()["pool"] == "process"
        body = _missions(graph_file, 1, 5, seed=4)[0]
        data = test_client.post("/v1/itinerary", json=body).json()
        expected = load_stack("itinerary/default").solve(
            Mission.create(graph, body["start"], body["dest"], body["mandatory"]))
        assert data["solution"]["path"] == expected.solution["path"]
        refused = test_client.post("/v1/itinerary", json={"start": 0, "dest": 999})
        assert refused.status_code == 400 and refused.json()["field"] == "dest"


# -- the operator page ---------------------------------------------------------------------------

def test_operator_page_has_no_external_asset(client: TestClient) -> None:
    import re

    page = client.get("/")
    assert page.status_code == 200 and "text/html" in page.headers["content-type"]
    html = page.text
    assert 'id="map"' in html and 'id="solve"' in html
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", html)
    assert not re.search(r"@import|url\(\s*['\"]?(https?:)?//", html)


def test_two_services_in_one_process_keep_their_own_graphs(client: TestClient,
                                                           tmp_path: Path) -> None:
    from maneuver.problems.itinerary import generators
    from maneuver.problems.itinerary.formats.io import write_graph

    other = tmp_path / "other.json"
    write_graph(generators.terrain_graph(12, seed=9), other)
    with _client(other) as second:
        assert second.post("/v1/itinerary", json={"start": 0, "dest": 1}).status_code == 200
        # the first service still solves on its own graph, named "terrain"
        first = client.post("/v1/itinerary", json={"start": 0, "dest": 30})
        assert first.status_code == 200, first.text
        assert second.post("/v1/itinerary", json={"graph": "terrain", "start": 0,
                                                  "dest": 1}).status_code == 400


def test_a_dead_worker_process_is_a_500_and_the_pool_restarts(
        graph_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import os

    real = worker.solve

    def dies_on_start_0(job: Any) -> dict[str, Any]:
        if job.start == 0:
            os._exit(3)  # a worker process killed mid-solve (segfault, OOM killer)
        return real(job)

    monkeypatch.setattr(worker, "solve", dies_on_start_0)  # forked workers inherit it
    with _client(graph_file, pool="process", workers=1) as test_client:
        died = test_client.post("/v1/itinerary", json={"start": 0, "dest": 1})
        assert died.status_code == 500
        assert "worker died" in died.json()["error"]
        after = test_client.post("/v1/itinerary", json={"start": 2, "dest": 1})
        assert after.status_code == 200 and after.json()["status"] == "optimal"


def test_a_solve_past_its_budget_is_a_504_and_frees_its_worker(
        graph_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A solve that ignores its time limit (none of ours does: this one is made to) is
    answered 504 after the grace, its worker process stopped and the pool rebuilt, so
    the next mission is served by the only worker there is."""
    real = worker.solve

    def hangs_on_start_0(job: Any) -> dict[str, Any]:
        if job.start == 0:
            time.sleep(600)
        return real(job)

    monkeypatch.setattr(worker, "solve", hangs_on_start_0)  # forked workers inherit it
    with _client(graph_file, pool="process", workers=1, max_queue=0) as test_client:
        started = time.monotonic()
        hung = test_client.post("/v1/itinerary", json={"start": 0, "dest": 1,
                                                       "time_limit": 0.5})
        assert hung.status_code == 504
        assert hung.json()["field"] == "time_limit"
        assert time.monotonic() - started < 60  # the grace (2 s), never the 600 s sleep
        after = test_client.post("/v1/itinerary", json={"start": 2, "dest": 1})
        assert after.status_code == 200 and after.json()["status"] == "optimal"
        assert test_client.get("/healthz").json()["in_flight"] == 0


HOSTILE = [None, True, False, 0, -1, 39, 40, 10**30, 1.5, float("inf"), "", "0", "x" * 500,
           [], [0], [0, 1], [1.0, 2.0], [True, 1], [[0, 1]], {}, {"a": 1}, [0] * 30,
           list(range(30)), [[1.0, 2.0]] * 3, 1e-300, "itinerary/default", "terrain"]


def test_hostile_bodies_are_answered_200_or_400_never_500(client: TestClient) -> None:
    """Seeded random combinations of hostile values in every field (no request may crash
    the service: each is a 200 or a 4xx with the error shape)."""
    import random

    rng = random.Random(13)
    keys = ("graph", "start", "dest", "mandatory", "stack", "time_limit", "extra",
            "excluded_nodes", "excluded_edges", "max_crossings", "edge_max_crossings")
    for _ in range(300):
        body = {key: rng.choice(HOSTILE) for key in keys if rng.random() < 0.7}
        content = json.dumps(body, allow_nan=True)
        answer = client.post("/v1/itinerary", content=content,
                             headers={"content-type": "application/json"})
        assert answer.status_code in (200, 400), (body, answer.text)
        if answer.status_code == 400:
            assert set(answer.json()) == {"error", "field", "value"}, body
