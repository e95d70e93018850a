"""``maneuver generate multicriteria``: mission files that read back and solve, seeded,
weather classes as asked, route constraints kept, a terrain file referred to by a
relative path, bad options on one line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from maneuver.budget import Budget
from maneuver.problems.multicriteria.model import read_multicriteria_mission
from maneuver.problems.multicriteria.terrain import generate_terrain, terrain_to_node_link
from maneuver.stack import load_stack


def _generate(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "maneuver.cli.main", "generate",
                           "multicriteria", *args], capture_output=True, text=True,
                          check=False)


def test_missions_read_back_solve_and_keep_their_constraints(tmp_path):
    out = tmp_path / "m"
    done = _generate("--nodes", "25", "--count", "4", "--mandatory", "2",
                     "--exclude-nodes", "2", "--max-crossings", "2", "-o", str(out))
    assert done.returncode == 0, done.stderr
    files = sorted(out.glob("mission-*.json"))
    assert len(files) == 4
    stack = load_stack("multicriteria/pco")
    classes = []
    for path in files:
        instance = read_multicriteria_mission(path)
        classes.append(instance.weather.category)
        constraints = instance.mission.constraints
        assert len(constraints.excluded_nodes) == 2 and constraints.max_crossings == 2
        assert instance.terrain.graph.n == 25
        result = stack.solve(instance, Budget(time_limit=60))
        assert result.status in ("optimal", "infeasible")
        if result.status == "optimal":
            assert not set(constraints.excluded_nodes) & set(result.solution["path"])
    assert classes == ["fine", "moderate", "difficult", "fine"]
    again = tmp_path / "again"
    assert _generate("--nodes", "25", "--count", "4", "--mandatory", "2",
                     "--exclude-nodes", "2", "--max-crossings", "2",
                     "-o", str(again)).returncode == 0
    assert [p.read_text() for p in files] == [
        p.read_text() for p in sorted(again.glob("mission-*.json"))]


def test_one_class_and_a_terrain_file(tmp_path):
    terrain_file = tmp_path / "maps" / "t.json"
    terrain_file.parent.mkdir()
    terrain_file.write_text(json.dumps(terrain_to_node_link(generate_terrain(20, 4))))
    out = tmp_path / "missions"
    done = _generate("--terrain", str(terrain_file), "--weather", "difficult", "--count",
                     "2", "--method", "uniform", "-o", str(out))
    assert done.returncode == 0, done.stderr
    for path in sorted(out.glob("*.json")):
        data = json.loads(path.read_text())
        assert data["terrain"] == str(Path("..") / "maps" / "t.json")
        instance = read_multicriteria_mission(path)
        assert instance.weather.category == "difficult"
        assert instance.terrain.graph.n == 20


@pytest.mark.parametrize(("flag", "value"), [("--count", "0"), ("--nodes", "2"),
                                             ("--max-crossings", "0"), ("--side", "-1"),
                                             ("--terrain", "missing.json"),
                                             ("--mandatory", "99")])
def test_a_bad_option_is_one_line(tmp_path, flag, value):
    done = _generate("--nodes", "20", flag, value, "-o", str(tmp_path / "x"))
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and flag in lines[0], done.stderr
    assert not (tmp_path / "x").exists() or not list((tmp_path / "x").iterdir())
