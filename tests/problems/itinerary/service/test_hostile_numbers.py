"""Integers of hundreds of digits in a request: each is a 400 naming its field, with
the value shortened, never a 500 (``float()`` of such an integer raises)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("fastapi", reason="the serve extra is not installed: pip install "
                                      "'maneuver[serve]'")

from fastapi.testclient import TestClient

from maneuver.errors import InputError
from maneuver.problems.itinerary.constraints import MAX_CROSSING_LIMIT
from maneuver.problems.itinerary.formats.io import read_graph
from maneuver.problems.itinerary.service.app import create_app
from maneuver.problems.itinerary.service.errors import MAX_VALUE_CHARS, json_safe
from maneuver.problems.itinerary.service.settings import Settings

HUGE = "1" + "0" * 400
"""A 401-digit JSON integer: beyond a double's range (about 1.8e308)."""

SHORT = "10000000000000000000... (401 digits)"


def _huge(raw: str) -> str:
    """``raw`` with each ``HUGE`` token replaced by the 401-digit integer."""
    return raw.replace("HUGE", HUGE)


@pytest.fixture(scope="module")
def client(graph_file: Path) -> Iterator[TestClient]:
    settings = Settings(graphs=(graph_file,), pool="thread", workers=1,
                        stacks=("itinerary/default", "itinerary/flow"))
    with TestClient(create_app(settings), raise_server_exceptions=False) as test_client:
        yield test_client


@pytest.fixture(scope="module")
def edge(graph_file: Path) -> tuple[Any, Any]:
    graph = read_graph(graph_file)
    return graph.node_ids[graph.edge_tails[0]], graph.node_ids[graph.edge_heads[0]]


def _post(client: TestClient, raw: str) -> dict[str, Any]:
    answer = client.post("/v1/itinerary", content=raw.encode(),
                         headers={"content-type": "application/json"})
    assert answer.status_code == 400, answer.text
    data = answer.json()
    assert set(data) == {"error", "field", "value"}
    assert "\n" not in data["error"] and len(data["error"]) < 300
    return data


CASES = [
    (_huge('{"start": [HUGE, 1], "dest": 1}'), "start", [SHORT, 1]),
    (_huge('{"start": [1, -HUGE], "dest": 1}'), "start", [1, "-" + SHORT[:19] + SHORT[20:]]),
    (_huge('{"start": 0, "dest": [HUGE, 2]}'), "dest", [SHORT, 2]),
    (_huge('{"start": HUGE, "dest": 1}'), "start", SHORT),
    (_huge('{"start": 0, "dest": HUGE}'), "dest", SHORT),
    (_huge('{"start": 0, "dest": 1, "mandatory": [2, HUGE]}'), "mandatory[1]", SHORT),
    (_huge('{"start": 0, "dest": 1, "mandatory": [[HUGE, 3]]}'), "mandatory[0]", [SHORT, 3]),
    (_huge('{"start": 0, "dest": 1, "time_limit": HUGE}'), "time_limit", SHORT),
    (_huge('{"start": 0, "dest": 1, "time_limit": -HUGE}'), "time_limit",
     "-" + SHORT[:19] + SHORT[20:]),
    (_huge('{"start": 0, "dest": 1, "stack": "itinerary/flow", "max_crossings": HUGE}'),
     "max_crossings", SHORT),
    (_huge('{"start": 0, "dest": 1, "excluded_nodes": [HUGE]}'), "excluded_nodes", SHORT),
    (_huge('{"start": 0, "dest": 1, "excluded_edges": [[HUGE, 2]]}'), "excluded_edges",
     SHORT),
    (_huge('{"graph": HUGE, "start": 0, "dest": 1}'), "graph", SHORT),
    (_huge('{"start": 0, "dest": 1, "stack": HUGE}'), "stack", SHORT),
]


@pytest.mark.parametrize(("raw", "field", "value"), CASES)
def test_a_huge_integer_is_a_400_naming_its_field(client: TestClient, raw: str, field: str,
                                                  value: Any) -> None:
    data = _post(client, raw)
    assert data["field"] == field
    assert data["value"] == value


def test_a_huge_edge_crossing_limit_is_refused(client: TestClient,
                                               edge: tuple[Any, Any]) -> None:
    u, v = edge
    raw = ('{"start": 0, "dest": 1, "stack": "itinerary/flow", '
           f'"edge_max_crossings": [[{u}, {v}, {HUGE}]]}}')
    data = _post(client, raw)
    assert data["field"] == "edge_max_crossings"
    assert data["value"] == [u, v, SHORT]
    assert "2**53" in data["error"]


def test_a_huge_node_of_an_edge_limit_is_refused(client: TestClient,
                                                 edge: tuple[Any, Any]) -> None:
    raw = ('{"start": 0, "dest": 1, "stack": "itinerary/flow", '
           f'"edge_max_crossings": [[{HUGE}, {edge[1]}, 2]]}}')
    data = _post(client, raw)
    assert data["field"] == "edge_max_crossings"
    assert data["value"] == SHORT
    assert HUGE not in data["error"] and SHORT in data["error"]


def test_crossing_limits_up_to_two_to_the_53_are_solved(client: TestClient,
                                                        edge: tuple[Any, Any]) -> None:
    u, v = edge
    body = {"start": 0, "dest": 1, "stack": "itinerary/flow",
            "max_crossings": MAX_CROSSING_LIMIT,
            "edge_max_crossings": [[u, v, MAX_CROSSING_LIMIT]]}
    assert client.post("/v1/itinerary", json=body).status_code == 200
    over = _post(client, '{"start": 0, "dest": 1, "stack": "itinerary/flow", '
                         f'"max_crossings": {MAX_CROSSING_LIMIT + 1}}}')
    assert (over["field"], over["value"]) == ("max_crossings", MAX_CROSSING_LIMIT + 1)


def test_an_osrm_coordinate_of_hundreds_of_digits_is_refused(client: TestClient) -> None:
    answer = client.get(f"/trip/v1/driving/{HUGE},1;2,3")
    assert answer.status_code == 400
    assert answer.json()["field"] == "coordinates[0]"


def test_a_huge_unknown_field_name_is_shortened(client: TestClient) -> None:
    data = _post(client, '{"start": 0, "dest": 1, "%s": 1}' % ("x" * 5000))
    assert len(data["field"]) == MAX_VALUE_CHARS


def test_values_and_messages_are_shortened() -> None:
    assert json_safe(10 ** 30) == 10 ** 30  # a long but readable integer stays a number
    assert json_safe(int(HUGE)) == SHORT
    # the error itself quotes a huge value shortened, as the service echoes it
    message = str(InputError("unknown node", field="excluded_nodes", value=int(HUGE)))
    assert message == f"field 'excluded_nodes': unknown node (got {SHORT})"
    small = InputError("unknown node", field="excluded_nodes", value=7)
    assert str(small) == "field 'excluded_nodes': unknown node (got 7)"
