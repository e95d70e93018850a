"""Points no map can hold are refused before the nearest-node query.

A coordinate of hundreds of digits used to raise ``OverflowError`` (``float()`` of
the int) and ``[1e308, 1e308]`` an ``IndexError`` (the squared distance overflows,
so the KD-tree finds no nearest node): both are one line naming the field now.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.formats.io import write_graph
from maneuver.problems.itinerary.maps.snapping import MAX_COORDINATE, point_problem

HUGE = 10**400


@pytest.mark.parametrize("point", [[HUGE, 1.0], [1.0, -HUGE], [1e308, 1e308],
                                   [MAX_COORDINATE * 10, 0.0], [float("nan"), 0.0]])
def test_points_beyond_any_map_are_refused(point) -> None:
    assert point_problem(point, geographic=False) is not None


@pytest.mark.parametrize("point", [[0, 0], [MAX_COORDINATE, -MAX_COORDINATE], [12.5, 3]])
def test_points_within_range_are_accepted(point) -> None:
    assert point_problem(point, geographic=False) is None


@pytest.mark.parametrize("start", [[HUGE, 1.0], [1e308, 1e308]])
def test_the_cli_refuses_them_on_one_line(tmp_path: Path, start) -> None:
    graph = generators.terrain_graph(20, seed=2)
    graph_file = tmp_path / "g.json"
    write_graph(graph, graph_file)
    mission = tmp_path / "m.json"
    mission.write_text(json.dumps({"start": start, "dest": graph.node_ids[1],
                                   "mandatory": [graph.node_ids[2]]}))
    done = subprocess.run([sys.executable, "-m", "maneuver.cli.main", "solve",
                           str(graph_file), str(mission)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and "field 'start'" in done.stderr
