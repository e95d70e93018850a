"""Settings of ``maneuver serve``: flags, else environment variables, else defaults.

The online phase (thesis §1.1) runs as a long-lived service, usually started by a
supervisor (systemd, a container) that passes its configuration through the
environment; a person starting it by hand uses flags.  Every setting therefore has
both, a flag winning over its variable.  Every value is checked here, before any
graph is loaded, so a bad setting is one line naming the flag (or variable) and the
value, and exit code 2.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from maneuver.budget import check_time_limit
from maneuver.errors import ConfigError

DEFAULT_STACK = "itinerary/default"
POOL_KINDS = ("process", "thread")

#: ``setting -> (flag, environment variable)``; the variable of a list setting holds
#: its items separated by ``os.pathsep`` (graphs) or commas (stacks).
ENVIRONMENT: dict[str, tuple[str, str]] = {
    "graphs": ("--graph", "MANEUVER_SERVE_GRAPHS"),
    "weight": ("--weight", "MANEUVER_SERVE_WEIGHT"),
    "host": ("--host", "MANEUVER_SERVE_HOST"),
    "port": ("--port", "MANEUVER_SERVE_PORT"),
    "workers": ("--workers", "MANEUVER_SERVE_WORKERS"),
    "pool": ("--pool", "MANEUVER_SERVE_POOL"),
    "max_queue": ("--max-queue", "MANEUVER_SERVE_MAX_QUEUE"),
    "max_mandatory": ("--max-mandatory", "MANEUVER_SERVE_MAX_MANDATORY"),
    "max_time_limit": ("--max-time-limit", "MANEUVER_SERVE_MAX_TIME_LIMIT"),
    "max_body_bytes": ("--max-body-bytes", "MANEUVER_SERVE_MAX_BODY_BYTES"),
    "stacks": ("--stack", "MANEUVER_SERVE_STACKS"),
}


def _default_workers() -> int:
    """One solve worker per core, at most 4 (the HTTP loop needs a core too)."""
    return max(1, min(4, os.cpu_count() or 1))


@dataclass(frozen=True)
class Settings:
    """What a service loads and the limits it enforces on every request.

    ``stacks[0]`` is the stack a request without ``"stack"`` gets; ``max_time_limit``
    is both the cap on a request's ``time_limit`` and the budget of a request that
    names none.  ``workers + max_queue`` solves may be in flight; one more is answered
    503 at once rather than queued without bound.
    """

    graphs: tuple[Path, ...]
    weight: str | None = None
    host: str = "127.0.0.1"
    port: int = 8000
    workers: int = field(default_factory=_default_workers)
    pool: str = "process"
    max_queue: int = 32
    max_mandatory: int = 25
    max_time_limit: float = 10.0
    max_body_bytes: int = 64 * 1024
    stacks: tuple[str, ...] = (DEFAULT_STACK,)

    def __post_init__(self) -> None:
        _check(self)

    @property
    def capacity(self) -> int:
        """Solves that may be in flight (running or queued) before a 503."""
        return self.workers + self.max_queue


def _where(name: str) -> str:
    flag, variable = ENVIRONMENT[name]
    return f"{flag} / {variable}"


def _integer(name: str, value: Any, minimum: int, maximum: int | None = None) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum or (
            maximum is not None and value > maximum):
        upper = f" and <= {maximum}" if maximum is not None else ""
        raise ConfigError(f"must be an integer >= {minimum}{upper}", source="maneuver serve",
                          field=_where(name), value=value)


def _check(settings: Settings) -> None:
    """Refuse any setting out of range (one line: flag / variable, value)."""
    if not settings.graphs:
        raise ConfigError("name at least one graph file (--graph FILE, repeatable, or "
                          "MANEUVER_SERVE_GRAPHS=a.graphml:b.json)", source="maneuver serve",
                          field=_where("graphs"))
    for path in settings.graphs:
        if not Path(path).is_file():
            raise ConfigError("no such graph file", source="maneuver serve",
                              field=_where("graphs"), value=str(path))
    if settings.weight is not None and (not isinstance(settings.weight, str)
                                        or not settings.weight.strip()):
        raise ConfigError("must be an edge attribute name", source="maneuver serve",
                          field=_where("weight"), value=settings.weight)
    if not isinstance(settings.host, str) or not settings.host.strip():
        raise ConfigError("must be a host name or address", source="maneuver serve",
                          field=_where("host"), value=settings.host)
    _integer("port", settings.port, 0, 65535)
    _integer("workers", settings.workers, 1, 64)
    _integer("max_queue", settings.max_queue, 0)
    _integer("max_mandatory", settings.max_mandatory, 0)
    _integer("max_body_bytes", settings.max_body_bytes, 64)
    if settings.pool not in POOL_KINDS:
        raise ConfigError(f"must be one of {', '.join(POOL_KINDS)}", source="maneuver serve",
                          field=_where("pool"), value=settings.pool)
    if settings.pool == "process" and "fork" not in multiprocessing.get_all_start_methods():
        raise ConfigError("worker processes are forked after loading, and this platform "
                          "cannot fork: use --pool thread", source="maneuver serve",
                          field=_where("pool"), value=settings.pool)
    limit = settings.max_time_limit
    check_time_limit(limit, source="maneuver serve", field=_where("max_time_limit"))
    if not settings.stacks or any(not isinstance(s, str) or not s for s in settings.stacks):
        raise ConfigError("name at least one stack (see 'maneuver stacks')",
                          source="maneuver serve", field=_where("stacks"),
                          value=settings.stacks)


def _parse(name: str, text: str, kind: type) -> Any:
    """A variable's text as ``kind`` (int or float), or a ConfigError naming it."""
    try:
        return kind(text)
    except ValueError:
        raise ConfigError(f"must be {'an integer' if kind is int else 'a number'}",
                          source="maneuver serve", field=_where(name), value=text) from None


def settings_from_args(args: Any, environ: Mapping[str, str] | None = None) -> Settings:
    """Settings from parsed ``maneuver serve`` flags, then ``environ`` (default
    ``os.environ``), then the defaults.  Raises ConfigError on any bad value."""
    environ = os.environ if environ is None else environ
    values: dict[str, Any] = {}
    kinds = {"port": int, "workers": int, "max_queue": int, "max_mandatory": int,
             "max_body_bytes": int, "max_time_limit": float}
    for name, (_, variable) in ENVIRONMENT.items():
        given = getattr(args, name, None)
        if given is not None and given != []:
            values[name] = tuple(given) if isinstance(given, list) else given
            continue
        text = environ.get(variable)
        if text is None or not text.strip():
            continue
        if name == "graphs":
            values[name] = tuple(Path(p) for p in text.split(os.pathsep) if p)
        elif name == "stacks":
            values[name] = tuple(s.strip() for s in text.split(",") if s.strip())
        elif name in kinds:
            values[name] = _parse(name, text.strip(), kinds[name])
        else:
            values[name] = text.strip()
    values["graphs"] = tuple(Path(p) for p in values.get("graphs", ()))
    return Settings(**values)
