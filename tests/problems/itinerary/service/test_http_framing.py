"""Requests a parser cannot frame, over a real socket: the service's JSON error, never
uvicorn's text/plain 400, whichever parser (h11, httptools) runs."""

from __future__ import annotations

import importlib.util
import json
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("fastapi", reason="the serve extra is not installed: pip install "
                                      "'maneuver[serve]'")
uvicorn = pytest.importorskip("uvicorn", reason="the serve extra is not installed: pip "
                                                "install 'maneuver[serve]'")

from maneuver.problems.itinerary.service import app as service_app  # noqa: E402
from maneuver.problems.itinerary.service.protocol import framing_error, json_error_protocol  # noqa: E402
from maneuver.problems.itinerary.service.settings import Settings  # noqa: E402

KINDS = ["h11", pytest.param("httptools", marks=pytest.mark.skipif(
    importlib.util.find_spec("httptools") is None, reason="httptools is not installed"))]
BODY = b'{"start": 0, "dest": 9}'


@pytest.fixture(scope="module", params=KINDS)
def port(request: pytest.FixtureRequest, graph_file: Path) -> Iterator[int]:
    """A served app on a loopback port, uvicorn in a thread with the service's
    protocol over parser ``request.param``."""
    app = service_app.create_app(Settings(graphs=(graph_file,), pool="thread", workers=1))
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen()
    config = uvicorn.Config(app, log_level="critical", http=json_error_protocol(request.param))
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started and thread.is_alive() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert server.started
    yield sock.getsockname()[1]
    server.should_exit = True
    thread.join(10)
    sock.close()


def _exchange(port: int, content_length: bytes, body: bytes = BODY) -> tuple[int, dict, str]:
    """Send one raw POST, read the answer until the server closes; (status, JSON body,
    content type)."""
    with socket.create_connection(("127.0.0.1", port), timeout=5) as conn:
        conn.sendall(b"POST /v1/itinerary HTTP/1.1\r\nHost: test\r\nContent-Type: "
                     b"application/json\r\nContent-Length: " + content_length +
                     b"\r\n\r\n" + body)
        data = b""
        while True:
            chunk = conn.recv(65536)
            if not chunk:
                break
            data += chunk
    head, _, payload = data.partition(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    headers = dict(line.lower().split(": ", 1) for line in lines[1:])
    return int(lines[0].split()[1]), json.loads(payload), headers["content-type"]


@pytest.mark.parametrize("value", ["abc", "-1", "1e3", "+23", "9" * 30])
def test_malformed_content_length_is_a_json_400_naming_it(port: int, value: str) -> None:
    status, answer, content_type = _exchange(port, value.encode())
    assert status == 400
    assert content_type == "application/json"
    assert answer["field"] == "Content-Length"
    assert answer["value"] == value
    assert "non-negative integer" in answer["error"]


def test_content_length_larger_than_the_body_is_a_json_408(
        port: int, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(service_app, "BODY_SECONDS", 0.3)
    status, answer, content_type = _exchange(port, b"100")
    assert (status, content_type) == (408, "application/json")
    assert answer["field"] == "Content-Length" and answer["value"] == "100"
    assert f"stopped at {len(BODY)} bytes" in answer["error"]


def test_a_well_framed_request_is_still_solved(port: int) -> None:
    with socket.create_connection(("127.0.0.1", port), timeout=5) as conn:
        conn.sendall(b"POST /v1/itinerary HTTP/1.1\r\nHost: test\r\nConnection: close\r\n"
                     b"Content-Length: " + str(len(BODY)).encode() + b"\r\n\r\n" + BODY)
        data = b""
        while chunk := conn.recv(65536):
            data += chunk
    assert data.startswith(b"HTTP/1.1 200")
    assert json.loads(data.partition(b"\r\n\r\n")[2])["status"] == "optimal"


def test_framing_error_names_the_latest_head() -> None:
    earlier = b"POST / HTTP/1.1\r\nContent-Length: 2\r\n\r\n{}"
    bad = framing_error(earlier + b"POST / HTTP/1.1\r\ncontent-length:  x7 \r\n\r\n")
    assert (bad.field, bad.value) == ("Content-Length", "x7")
    twice = framing_error(b"POST / HTTP/1.1\r\nContent-Length: 2\r\nContent-Length: 3\r\n")
    assert (twice.field, twice.value) == ("Content-Length", ["2", "3"])
    other = framing_error(b"GARBAGE\r\n\r\n")
    assert other.field is None and other.status == 400
