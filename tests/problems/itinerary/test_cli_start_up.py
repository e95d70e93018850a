"""Asking the itinerary whether files are its own stays cheap: ``maneuver solve``
without ``--stack`` asks every problem (``ProblemSpec.recognizes``), and importing
numpy, scipy and networkx for that would cost most of a second before any work."""

from __future__ import annotations

HEAVY = ("numpy", "scipy", "networkx", "highspy", "cvxpy", "torch")

PROBE = """
import sys
from maneuver.problems.itinerary import cli
print(cli.recognizes(cli.example_mission_path()))
print(",".join(sorted({m.split('.')[0] for m in sys.modules} & set(HEAVY))))
""".replace("HEAVY", repr(HEAVY))


def test_recognizing_a_mission_file_imports_no_numerics(python_output):
    recognized, heavy = (python_output(PROBE) + "\n").split("\n", 1)
    assert recognized == "True"
    assert heavy.strip() == "", f"recognizes imported {heavy.strip()}"
