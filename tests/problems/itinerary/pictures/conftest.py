"""Fixtures of the picture tests: crisis-22 solved once by ``itinerary/default``, and a
3 x 3 grid with positions whose itineraries are written by hand (their pixels are known).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from maneuver.budget import Budget
from maneuver.problems.itinerary.formats.io import read_mission
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.result import Result
from maneuver.stack import load_stack

EXAMPLE = (Path(__file__).resolve().parents[4] / "problems" / "itinerary" / "examples"
           / "crisis-22.json")


@pytest.fixture(scope="session")
def crisis() -> tuple[Mission, Result]:
    """crisis-22 and its proven optimum."""
    mission = read_mission(EXAMPLE)
    result = load_stack("itinerary/default").solve(mission, Budget(time_limit=60))
    assert result.status == "optimal"
    return mission, result


@pytest.fixture(scope="session")
def example_file() -> Path:
    return EXAMPLE


def grid(directed: bool = False, positions: bool = True) -> Graph:
    """Nodes ``3 r + c`` at ``(c, r)``, unit edges between 4-neighbours."""
    edges = []
    for r in range(3):
        for c in range(3):
            v = 3 * r + c
            if c < 2:
                edges.append((v, v + 1, 1.0))
            if r < 2:
                edges.append((v, v + 3, 1.0))
    if directed:
        edges += [(b, a, 1.0) for a, b, _ in edges]
    pos = [(v % 3, v // 3) for v in range(9)] if positions else None
    return Graph.from_edges(range(9), edges, directed=directed, positions=pos)


def walk_result(path: list[int], order: list[int], cost: float | None = None) -> Result:
    """A feasible result of ``path`` (cost: its length on the unit grid by default)."""
    cost = float(len(path) - 1) if cost is None else cost
    return Result(status="feasible", solution={"path": path, "order": order, "cost": cost},
                  objective=cost)


@pytest.fixture
def make_grid():
    """:func:`grid` (a fixture: test modules cannot import a conftest)."""
    return grid


@pytest.fixture
def make_result():
    """:func:`walk_result`."""
    return walk_result
