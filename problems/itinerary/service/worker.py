"""What a solve worker holds and runs: the graphs and its own assembled stacks.

A worker (a thread, or a process forked from the server after the graphs were
loaded and their shortest paths warmed, so it inherits them without reloading)
assembles every stack a request may name once, when it starts, then answers jobs
with ``Stack.solve``: the same path as ``maneuver solve`` (docs/architecture.md,
"There is no second way to solve").  The answer is the Result as plain JSON data,
so a process sends back a small dict rather than objects.
"""

from __future__ import annotations

import ctypes
import json
import multiprocessing
import os
import signal
import sys
import threading
from typing import Any

from maneuver.budget import Budget
from maneuver.errors import ConfigError, InputError
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.problems.itinerary.service.errors import json_safe
from maneuver.problems.itinerary.service.missions import SolveJob
from maneuver.stack import Stack, load_stack

_PR_SET_PDEATHSIG = 1
_local = threading.local()


def assemble_stacks(names: tuple[str, ...]) -> dict[str, Stack]:
    """Every stack by name, each assembled once (raises ConfigError on a bad name)."""
    return {name: load_stack(name) for name in names}


def _die_with_parent() -> None:
    """In a worker process (Linux): be sent SIGTERM when the server dies, even killed
    with SIGKILL; a forked worker otherwise waits forever on a queue its siblings
    keep open."""
    if multiprocessing.parent_process() is None:
        return
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C stops the server, which stops us
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):  # no prctl: the pool's own shutdown still applies
        return
    if os.getppid() != multiprocessing.parent_process().pid:
        os._exit(0)  # the server died before prctl took effect


def start_worker(graphs: dict[str, Graph], stacks: tuple[str, ...]) -> None:
    """Pool initializer: this worker's graphs (a forked process inherits them from the
    server: initializer arguments are not pickled under ``fork``) and its own stacks,
    assembled once.  Kept per worker thread, so two services in one process (tests)
    never see each other's graphs."""
    _die_with_parent()
    _local.graphs = graphs
    _local.stacks = assemble_stacks(tuple(stacks))


def _state() -> tuple[dict[str, Graph], dict[str, Stack]]:
    graphs = getattr(_local, "graphs", None)
    if graphs is None:
        raise RuntimeError("solve called outside a service worker (no start_worker)")
    return graphs, _local.stacks


def ping(barrier: threading.Barrier | None = None) -> int:
    """The worker's process id (used to start every worker before serving).  A thread
    pool starts a thread per task only while none is idle: the ``barrier`` holds each
    ping until every worker thread runs one."""
    _state()
    if barrier is not None:
        barrier.wait(timeout=60)
    return os.getpid()


def solve(job: SolveJob) -> dict[str, Any]:
    """Solve one job: the Result as JSON data (``Result.to_json`` then parsed), or
    ``{"input_error": {...}}`` when the mission is refused (a 400, not a crash)."""
    graphs, stacks = _state()
    graph = graphs[job.graph]
    try:  # validated once, by the constructor
        mission = Mission(graph, job.start, job.dest, tuple(job.mandatory),
                          constraints=job.constraints)
        stacks[job.stack].check_instance(mission)  # a stack that cannot express a limit
    except (InputError, ConfigError) as exc:
        # str(exc) quotes the value already shortened (maneuver.errors.value_text)
        return {"input_error": {"error": str(exc), "field": exc.field,
                                "value": json_safe(exc.value)}}
    result = stacks[job.stack].solve(mission, Budget(time_limit=job.time_limit))
    return json.loads(result.to_json())
