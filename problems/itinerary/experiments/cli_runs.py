"""A mission solved the way a user solves it: ``maneuver solve GRAPH INSTANCE
--time-limit T --json`` in a fresh process, its wall time measured from outside.

Why: an in-process benchmark keeps the interpreter, the imports and the graph's
shortest paths warm; a user running the command pays for all of them.  The row
this gives (method ``default-cli`` of ``maneuver bench local-search``) is what the
command costs: start-up, reading the graph file, the per-mission shortest paths and
the search, within the limit it was given.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from maneuver.problems.itinerary.formats.io import write_instance
from maneuver.problems.itinerary.model import Mission

__all__ = ["solve_in_fresh_process"]

#: Seconds past the limit after which a command is killed (and its row says so).
GRACE_SECONDS = 30.0


def solve_in_fresh_process(graph_file: Path, mission: Mission, time_limit: float,
                           stack: str = "itinerary") -> dict[str, Any]:
    """Run the command on ``graph_file`` and ``mission`` (written to a temporary
    instance file); the parsed JSON result with ``wall_seconds`` added, or
    ``{"status": "unknown", "note": ...}`` when the command failed."""
    with tempfile.TemporaryDirectory() as folder:
        instance = Path(folder) / "instance.json"
        write_instance(mission, instance)
        command = [sys.executable, "-m", "maneuver.cli.main", "solve", str(graph_file),
                   str(instance), "--stack", stack, "--time-limit", f"{time_limit:g}",
                   "--json"]
        started = time.perf_counter()
        try:
            done = subprocess.run(command, capture_output=True, text=True, check=False,
                                  timeout=time_limit + GRACE_SECONDS)
        except subprocess.TimeoutExpired:
            return {"status": "unknown", "wall_seconds": time.perf_counter() - started,
                    "note": f"killed {GRACE_SECONDS:g} s past the limit"}
        wall = time.perf_counter() - started
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no output"])[-1]
        return {"status": "unknown", "wall_seconds": wall,
                "note": f"exit {done.returncode}: {last}"}
    result = json.loads(done.stdout)
    result["wall_seconds"] = wall
    return result
