"""``maneuver serve``: load the graphs, warm them, and answer missions over HTTP.

Every flag has an environment variable (``MANEUVER_SERVE_*``, listed in
:data:`~maneuver.problems.itinerary.service.settings.ENVIRONMENT` and
docs/service.md); a flag wins over its variable.  Bad settings and bad graph files
are a :class:`~maneuver.errors.ManeuverError` raised before the server starts, which
the CLI prints on one line with exit code 2.
"""

from __future__ import annotations

import argparse
import errno
import socket
from pathlib import Path
from typing import Any

from maneuver.errors import ConfigError, MissingDependencyError
from maneuver.problems.itinerary.service.settings import ENVIRONMENT, POOL_KINDS


def _help(name: str, text: str) -> str:
    return f"{text} (env {ENVIRONMENT[name][1]})"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``maneuver serve`` (defaults ``None``: the variable, then the
    default, fill what is not given)."""
    parser.add_argument("--graph", dest="graphs", type=Path, action="append", default=None,
                        metavar="FILE",
                        help=_help("graphs", "a graph file, named by its stem; repeatable"))
    parser.add_argument("--weight", default=None, metavar="ATTR",
                        help=_help("weight", "the edge attribute that is the cost (length, "
                                             "travel_time...; default: weight)"))
    parser.add_argument("--host", default=None,
                        help=_help("host", "address to listen on (default 127.0.0.1: this "
                                           "machine only)"))
    parser.add_argument("--port", type=int, default=None,
                        help=_help("port", "TCP port (default 8000)"))
    parser.add_argument("--workers", type=int, default=None,
                        help=_help("workers", "solve workers (default: the cores, at most 4)"))
    parser.add_argument("--pool", choices=POOL_KINDS, default=None,
                        help=_help("pool", "solve workers are forked processes (default) or "
                                           "threads"))
    parser.add_argument("--max-queue", type=int, default=None,
                        help=_help("max_queue", "solves waiting for a worker before a 503 "
                                                "(default 32)"))
    parser.add_argument("--max-mandatory", type=int, default=None,
                        help=_help("max_mandatory", "most mandatory nodes in a request "
                                                    "(default 25)"))
    parser.add_argument("--max-time-limit", type=float, default=None,
                        help=_help("max_time_limit", "cap on a request's time_limit, and the "
                                                     "budget of one without (s, default 10)"))
    parser.add_argument("--max-body-bytes", type=int, default=None,
                        help=_help("max_body_bytes", "largest request body (default 65536)"))
    parser.add_argument("--stack", dest="stacks", action="append", default=None,
                        metavar="NAME",
                        help=_help("stacks", "a stack requests may name; repeatable; the "
                                             "first is the default (default itinerary/"
                                             "default)"))


def _require_serve_extra() -> None:
    for module in ("fastapi", "uvicorn"):
        try:
            __import__(module)
        except ModuleNotFoundError:
            raise MissingDependencyError("maneuver serve", module, "serve") from None


def bind_socket(host: str, port: int) -> socket.socket:
    """A TCP socket bound to ``host:port`` and listening, or a ConfigError naming the
    flag at fault and its value.

    The server is handed this very socket (no second bind, so no race with another
    process taking the port in between), and it is bound before any graph is loaded:
    a port in use or an address this machine does not have is one line and exit 2 at
    once, not a uvicorn log line after a long warm-up."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((host.strip("[]"), port))
        sock.listen(2048)
    except OSError as exc:
        sock.close()
        reason = exc.strerror or str(exc)
        if exc.errno == errno.EADDRINUSE:
            raise ConfigError(f"cannot listen on {host}:{port}: {reason} (another server "
                              "holds the port; choose another)", source="maneuver serve",
                              field=" / ".join(ENVIRONMENT["port"]), value=port) from None
        if isinstance(exc, socket.gaierror) or exc.errno in (errno.EADDRNOTAVAIL,
                                                               errno.EAFNOSUPPORT):
            raise ConfigError(f"cannot listen on {host}:{port}: {reason} (not an address "
                              "of this machine)", source="maneuver serve",
                              field=" / ".join(ENVIRONMENT["host"]), value=host) from None
        raise ConfigError(f"cannot listen on {host}:{port}: {reason}",
                          source="maneuver serve", field="--host / --port",
                          value=f"{host}:{port}") from None
    sock.set_inheritable(False)
    return sock


def run(args: argparse.Namespace, host: Any = None) -> int:
    """Start the service; returns when it is stopped (Ctrl-C)."""
    _require_serve_extra()
    import uvicorn

    from maneuver.problems.itinerary.service.app import create_app
    from maneuver.problems.itinerary.service.protocol import json_error_protocol
    from maneuver.problems.itinerary.service.settings import settings_from_args

    settings = settings_from_args(args)
    sock = bind_socket(settings.host, settings.port)
    try:
        app = create_app(settings)
        service = app.state.service
        for served in service.graphs.values():
            print(f"graph {served.name}: {served.graph.n} nodes, {served.graph.m} edges, "
                  f"warmed in {served.warm_seconds:.2f} s", flush=True)
        print(f"stacks: {', '.join(settings.stacks)}; {settings.workers} {settings.pool} "
              f"workers, {settings.max_queue} queued at most", flush=True)
        port = sock.getsockname()[1]
        print(f"serving on http://{settings.host}:{port}/ (operator page), "
              f"/docs (API)", flush=True)
        config = uvicorn.Config(app, log_level="warning", access_log=False,
                                http=json_error_protocol())
        uvicorn.Server(config).run(sockets=[sock])
    finally:
        sock.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m maneuver.problems.itinerary.service.cli``: the same as ``maneuver
    serve`` (the load benchmark starts its server this way); one line and exit 2 on
    a user error."""
    import sys

    from maneuver.errors import ManeuverError

    parser = argparse.ArgumentParser(prog="maneuver serve")
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run(args)
    except ManeuverError as error:
        print(f"maneuver: error: {error}".replace("\n", " "), file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
