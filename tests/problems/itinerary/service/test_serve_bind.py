"""``maneuver serve`` binds its socket itself, before loading anything: a port in use or
an address this machine lacks is one line naming the flag and exit 2, and "serving on"
is printed only once the socket listens (the very socket uvicorn is handed)."""

from __future__ import annotations

import socket
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("fastapi", reason="the serve extra is not installed: pip install "
                                      "'maneuver[serve]'")
uvicorn = pytest.importorskip("uvicorn", reason="the serve extra is not installed: pip "
                                                "install 'maneuver[serve]'")

from maneuver.cli.main import main  # noqa: E402


@pytest.fixture
def held_port() -> Iterator[int]:
    """A loopback port another socket listens on."""
    with socket.socket() as holder:
        holder.bind(("127.0.0.1", 0))
        holder.listen()
        yield holder.getsockname()[1]


def _serve(capsys: pytest.CaptureFixture[str], graph_file: Path,
           *argv: str) -> tuple[int, str, str]:
    code = main(["serve", "--graph", str(graph_file), "--pool", "thread", "--workers", "1",
                 *argv])
    captured = capsys.readouterr()
    err = "\n".join(line for line in captured.err.splitlines()
                    if not line.startswith("maneuver: warning"))
    return code, captured.out, err


def test_a_port_in_use_is_one_line_naming_the_port(
        graph_file: Path, held_port: int, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _serve(capsys, graph_file, "--host", "127.0.0.1", "--port",
                            str(held_port))
    assert code == 2
    assert len(err.splitlines()) == 1
    assert err.startswith("maneuver: error: ") and "--port" in err
    assert f"(got {held_port})" in err and "in use" in err
    assert "serving on" not in out


def test_an_address_of_no_interface_is_one_line_naming_the_host(
        graph_file: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _serve(capsys, graph_file, "--host", "203.0.113.1", "--port", "0")
    assert code == 2
    assert len(err.splitlines()) == 1
    assert "--host" in err and "'203.0.113.1'" in err
    assert "serving on" not in out


def test_the_bound_socket_is_the_one_served(graph_file: Path, monkeypatch: pytest.MonkeyPatch,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    handed: dict[str, Any] = {}

    def run(server: Any, sockets: list[socket.socket] | None = None) -> None:
        handed["address"] = sockets[0].getsockname() if sockets else None

    monkeypatch.setattr(uvicorn.Server, "run", run)
    code, out, _ = _serve(capsys, graph_file, "--host", "127.0.0.1", "--port", "0")
    assert code == 0
    host, port = handed["address"]
    assert host == "127.0.0.1" and port > 0
    assert f"serving on http://127.0.0.1:{port}/" in out
