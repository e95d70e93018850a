"""The shipped multi-criteria example and ``maneuver demo multicriteria``: the example is
installed with the package, is what the generator writes for its options, is solved by
the default stack (PCO, thesis §5.2.3) without ``--stack``, and the demo prints a walk
through the mandatory nodes on the terrain, whose length is the distance it prints."""

from __future__ import annotations

import fnmatch
import importlib.resources
import itertools
import json
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from maneuver.examples import shipped_examples
from maneuver.problems.multicriteria.cli import EXAMPLE_MISSION, example_mission_path
from maneuver.problems.multicriteria.model import read_multicriteria_mission
from maneuver.specs import ProblemSpec

PACKAGE = "maneuver.problems.multicriteria"
NAME = f"multicriteria/{EXAMPLE_MISSION}"
PYPROJECT = Path(__file__).resolve().parents[3] / "pyproject.toml"
#: The generator options the example was written with (cli.py's module docstring).
GENERATED_WITH = ("--nodes", "30", "--seed", "3", "--weather", "moderate", "--count", "1",
                  "--mandatory", "3")


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "maneuver.cli.main", *args],
                          capture_output=True, text=True, cwd=cwd, timeout=300,
                          env={**os.environ, "MANEUVER_DISABLE_PLUGIN_AUTOLOAD": "1"},
                          check=False)


def test_the_example_is_found_through_the_package():
    resource = importlib.resources.files(PACKAGE) / "examples" / EXAMPLE_MISSION
    assert resource.is_file()
    assert Path(str(resource)) == example_mission_path()
    data = json.loads(resource.read_text(encoding="utf-8"))
    assert "terrain" in data and "weather" in data and data["mandatory"]
    assert len(resource.read_bytes()) < 4096


def test_the_example_is_package_data():
    """A wheel carries it: a package-data pattern of the problem matches its path."""
    patterns = tomllib.loads(PYPROJECT.read_text())["tool"]["setuptools"]["package-data"]
    assert any(fnmatch.fnmatch(f"examples/{EXAMPLE_MISSION}", pattern)
               for pattern in patterns[PACKAGE])


def test_the_example_is_what_the_generator_writes(tmp_path):
    done = run("generate", "multicriteria", *GENERATED_WITH, "-o", str(tmp_path / "out"))
    assert done.returncode == 0, done.stderr
    written = tmp_path / "out" / "mission-00000.json"
    assert written.read_bytes() == example_mission_path().read_bytes()


def test_only_the_multicriteria_problem_recognises_the_example(mc_host):
    path = example_mission_path()
    claims = [entry.spec.name for entry in mc_host.registry.entries("problem")
              if entry.spec.recognizes is not None and entry.spec.recognizes(path)]
    assert claims == ["multicriteria"]
    assert mc_host.registry.get(ProblemSpec, "multicriteria").demo is not None


def test_solve_without_a_stack_uses_the_multicriteria_default(tmp_path):
    done = run("solve", str(example_mission_path()), "--json", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["status"] == "optimal" and result["solver"] == "pco"
    by_name = run("solve", "--example", "multicriteria/moderate-30", "--json", cwd=tmp_path)
    assert by_name.returncode == 0, by_name.stderr
    assert json.loads(by_name.stdout)["solution"] == result["solution"]


def test_examples_lists_and_locates_it(mc_host, run_cli, capsys):
    assert shipped_examples(mc_host)[NAME] == example_mission_path()
    assert run_cli(["examples"]) == 0
    assert NAME in capsys.readouterr().out
    assert run_cli(["examples", "multicriteria/moderate-30"]) == 0
    assert Path(capsys.readouterr().out.strip()) == example_mission_path()


def _printed(out: str, label: str) -> str:
    lines = [line for line in out.splitlines() if line.startswith(label)]
    assert len(lines) == 1, out
    return lines[0].removeprefix(label).strip()


@pytest.fixture(scope="module")
def demo_output() -> str:
    done = run("demo", "multicriteria")
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_demo_prints_the_mission_the_status_and_the_walk(demo_output):
    instance = read_multicriteria_mission(example_mission_path())
    mission = instance.mission
    described = demo_output.splitlines()[0]
    assert described.startswith(f"mission: {EXAMPLE_MISSION}: {mission.graph.n} nodes")
    assert f"start {mission.start}, destination {mission.dest}" in described
    assert f"{instance.weather.category} weather" in described
    assert _printed(demo_output, "status:") == "optimal"
    assert _printed(demo_output, "solver:").split()[0] == "pco"
    path = [int(node) for node in _printed(demo_output, "path:").split()]
    assert path[0] == mission.start and path[-1] == mission.dest
    assert set(mission.mandatory) <= set(path)
    graph = mission.graph
    weight = {}
    for t, h, w in zip(graph.edge_tails, graph.edge_heads, graph.edge_weights, strict=True):
        a, b = graph.node_ids[t], graph.node_ids[h]
        weight[a, b] = weight[b, a] = float(w)
    length = sum(weight[step] for step in itertools.pairwise(path))
    distance = float(re.search(r"distance: ([0-9.]+) m", demo_output).group(1))
    assert distance == pytest.approx(length, abs=0.05)


def test_demo_without_a_problem_runs_the_multicriteria_demo_too():
    done = run("demo")
    assert done.returncode == 0, done.stderr
    assert f"mission: {EXAMPLE_MISSION}:" in done.stdout
