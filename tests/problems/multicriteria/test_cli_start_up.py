"""Asking the multi-criteria problem whether files are its own stays cheap: ``maneuver
solve`` without ``--stack`` asks every problem (``ProblemSpec.recognizes``), so the
DTNU and itinerary solves pay whatever importing this problem's cli costs; numpy,
scipy and networkx there would be most of a second before any work."""

from __future__ import annotations

HEAVY = ("numpy", "scipy", "networkx", "highspy", "cvxpy", "torch")

PROBE = """
import importlib.resources, sys
from pathlib import Path
from maneuver.problems.multicriteria import cli
dtnu = importlib.resources.files("maneuver.problems.dtnu") / "examples"
print(cli.recognizes(cli.example_mission_path()),
      cli.recognizes(Path(str(dtnu / "cimatti-figure-6-2.json"))))
print(",".join(sorted({m.split('.')[0] for m in sys.modules} & set(HEAVY))))
""".replace("HEAVY", repr(HEAVY))


def test_recognizing_files_imports_no_numerics(python_output) -> None:
    recognized, heavy = (python_output(PROBE) + "\n").split("\n", 1)
    assert recognized == "True False"
    assert heavy.strip() == "", f"recognizes imported {heavy.strip()}"
