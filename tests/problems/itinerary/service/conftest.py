"""Fixtures of the service tests: a small terrain graph file and a served app."""

from __future__ import annotations

from pathlib import Path

import pytest

from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.formats.io import write_graph


@pytest.fixture(scope="session")
def graph_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 40-node terrain graph with positions, served as ``terrain``."""
    path = tmp_path_factory.mktemp("service") / "terrain.json"
    write_graph(generators.terrain_graph(40, seed=3), path)
    return path
