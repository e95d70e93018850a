"""The ``maneuver`` command, through a subprocess, including every kind of bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from maneuver.result import Result, Status
from maneuver.testing import plugin_host_for_tests, shipped_stacks, stack_or_skip


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "maneuver.cli.main", *args],
                          capture_output=True, text=True, cwd=cwd, timeout=300,
                          env={**os.environ, "MANEUVER_DISABLE_PLUGIN_AUTOLOAD": "1"})


def write(path: Path, data) -> Path:
    path.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return path


GRAPH = {"directed": False, "nodes": [{"id": n} for n in "abcde"],
         "links": [{"source": "a", "target": "b", "weight": 1},
                   {"source": "b", "target": "c", "weight": 2},
                   {"source": "c", "target": "d", "weight": 1},
                   {"source": "d", "target": "e", "weight": 4},
                   {"source": "a", "target": "e", "weight": 10}]}


@pytest.fixture()
def mission_file(tmp_path):
    return write(tmp_path / "mission.json",
                 {"graph": GRAPH, "start": "a", "dest": "e", "mandatory": ["c", "d"]})


def test_demo_prints_an_itinerary():
    done = run("demo")
    assert done.returncode == 0, done.stderr
    assert "status:  optimal" in done.stdout
    assert "order:" in done.stdout and "path:" in done.stdout


def test_solve_json_has_the_result_fields(mission_file):
    done = run("solve", str(mission_file), "--json")
    assert done.returncode == 0, done.stderr
    result = Result.from_json(done.stdout)
    assert result.status is Status.OPTIMAL
    assert result.objective == 8.0 and result.bound == 8.0
    assert result.solution["path"] == ["a", "b", "c", "d", "e"]
    assert result.solution["order"] == ["c", "d"]
    assert "total_seconds" in result.stats


@pytest.mark.parametrize("stack", shipped_stacks(plugin_host_for_tests(), "itinerary"))
def test_every_shipped_stack_solves(pm, mission_file, stack):
    stack_or_skip(stack, pm)  # skipped, naming the extra, when one is missing
    done = run("solve", str(mission_file), "--stack", stack, "--json", "--time-limit", "30")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["objective"] == 8.0


def test_graph_plus_instance_files(tmp_path):
    graph = write(tmp_path / "g.json", GRAPH)
    instance = write(tmp_path / "i.json", {"start": "a", "dest": "a", "mandatory": ["e"]})
    done = run("solve", str(graph), str(instance), "--json")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["objective"] == 16.0


def test_generate_then_solve(tmp_path):
    graph = tmp_path / "terrain.json"
    done = run("generate", "itinerary", "graph", "--kind", "terrain", "--nodes", "22",
               "--seed", "4", "-o", str(graph))
    assert done.returncode == 0, done.stderr
    out = tmp_path / "missions"
    done = run("generate", "itinerary", "instances", "--graph", str(graph), "--mandatory", "6",
               "--gamma", "1", "--missions", "-o", str(out))
    assert done.returncode == 0, done.stderr
    files = sorted(out.glob("mission-*.json"))
    assert files
    done = run("solve", str(files[0]), "--json")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["status"] == "optimal"


def test_generate_refuses_an_output_under_a_file_in_one_line(tmp_path):
    graph = tmp_path / "g.json"
    assert run("generate", "itinerary", "graph", "--kind", "random", "--nodes", "8",
               "-o", str(graph)).returncode == 0
    blocker = tmp_path / "blocker"
    blocker.write_text("not a folder")
    for output in (blocker, blocker / "sub"):
        done = run("generate", "itinerary", "instances", "--graph", str(graph), "--method",
                   "uniform", "--count", "2", "--mandatory", "2", "-o", str(output))
        assert done.returncode == 2
        assert done.stderr.count("\n") == 1 and "--output" in done.stderr
        assert "is a file, not a folder" in done.stderr
    assert blocker.read_text() == "not a folder"


def test_a_cache_dir_that_is_a_file_is_one_line(tmp_path, mission_file):
    blocker = tmp_path / "cache"
    blocker.write_text("a file")
    done = subprocess.run([sys.executable, "-m", "maneuver.cli.main", "solve", str(mission_file)],
                          capture_output=True, text=True, timeout=300,
                          env={**os.environ, "MANEUVER_CACHE_DIR": str(blocker)})
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1 and "$MANEUVER_CACHE_DIR" in done.stderr
    assert blocker.read_text() == "a file"


def test_directed_terrain_graph_is_refused(tmp_path):
    done = run("generate", "itinerary", "graph", "--kind", "terrain", "--nodes", "8",
               "--directed", "-o", str(tmp_path / "g.json"))
    assert done.returncode == 2 and "--directed" in done.stderr
    assert not (tmp_path / "g.json").exists()


def test_plugins_lists_components_and_their_origin():
    done = run("plugins")
    assert done.returncode == 0, done.stderr
    for name in ("dp", "bnb", "astar", "flow", "closure_milp", "zeta", "mst", "highs", "local"):
        assert name in done.stdout
    assert "maneuver.problems.itinerary.plugin" in done.stdout


def test_stacks_lists_the_shipped_stacks():
    done = run("stacks")
    assert done.returncode == 0
    for name in ("itinerary/dp", "itinerary/bnb", "itinerary/astar", "itinerary/flow",
                 "itinerary/closure_milp"):
        assert name in done.stdout


def one_line_error(done, *fragments: str) -> None:
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("maneuver: error: ")
    assert "Traceback" not in done.stderr
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


BAD_MISSIONS = [
    ({"graph": GRAPH, "start": "z", "dest": "e", "mandatory": []}, ("start", "'z'")),
    ({"graph": GRAPH, "start": "a", "dest": "q", "mandatory": []}, ("dest", "'q'")),
    ({"graph": GRAPH, "dest": "e", "mandatory": []}, ("start",)),
    ({"graph": GRAPH, "start": "a", "mandatory": []}, ("dest",)),
    ({"graph": GRAPH, "start": "a", "dest": "e", "mandatory": ["c", "c"]}, ("mandatory", "'c'")),
    ({"graph": GRAPH, "start": "a", "dest": "e", "mandatory": ["x"]}, ("mandatory", "'x'")),
    ({"graph": GRAPH, "start": "a", "dest": "e", "mandatory": "c"}, ("mandatory",)),
    ({"graph": GRAPH, "start": "a", "dest": "e", "mandatory": [], "mandtory": []},
     ("mandtory",)),
]


@pytest.mark.parametrize("data, fragments", BAD_MISSIONS)
def test_bad_mission_fields(tmp_path, data, fragments):
    path = write(tmp_path / "bad.json", data)
    one_line_error(run("solve", str(path)), str(path), *fragments)


@pytest.mark.parametrize("weight, shown", [(-1, "-1"), ("NaN", "nan"), ("Infinity", "inf")])
def test_bad_weights(tmp_path, weight, shown):
    graph = json.loads(json.dumps(GRAPH))
    graph["links"][0]["weight"] = weight
    text = json.dumps({"graph": graph, "start": "a", "dest": "e", "mandatory": []})
    text = text.replace('"NaN"', "NaN").replace('"Infinity"', "Infinity")
    path = write(tmp_path / "bad.json", text)
    one_line_error(run("solve", str(path)), str(path), "weight")


def test_malformed_json(tmp_path):
    path = write(tmp_path / "broken.json", '{"graph": {')
    one_line_error(run("solve", str(path)), str(path))


def test_malformed_graphml(tmp_path):
    graph = write(tmp_path / "g.graphml", "<graphml><graph><node id='a'/>")
    instance = write(tmp_path / "i.json", {"start": "a", "dest": "a", "mandatory": []})
    one_line_error(run("solve", str(graph), str(instance)), str(graph))


def test_bad_edge_list_line(tmp_path):
    graph = write(tmp_path / "g.edgelist", "a b 1\nb c two\n")
    instance = write(tmp_path / "i.json", {"start": "a", "dest": "c", "mandatory": []})
    one_line_error(run("solve", str(graph), str(instance)), str(graph), "two")


def test_missing_file(tmp_path):
    one_line_error(run("solve", str(tmp_path / "absent.json")), "absent.json")


def test_unknown_stack_name_suggests(mission_file):
    one_line_error(run("solve", str(mission_file), "--stack", "itinerary/dpp"),
                   "unknown stack", "itinerary/dp")


def test_malformed_toml_stack(tmp_path, mission_file):
    stack = write(tmp_path / "s.toml", "problem = \n")
    one_line_error(run("solve", str(mission_file), "--stack", str(stack)), str(stack), "TOML")


def test_unknown_solver_in_stack(tmp_path, mission_file):
    stack = write(tmp_path / "s.toml", 'problem = "itinerary"\n[solver]\nname = "bnbb"\n')
    one_line_error(run("solve", str(mission_file), "--stack", str(stack)),
                   "unknown solver 'bnbb'", "did you mean 'bnb'")


def test_unknown_solver_option_in_stack(tmp_path, mission_file):
    stack = write(tmp_path / "s.toml",
                  'problem = "itinerary"\n[solver]\nname = "bnb"\ndominanse = true\n')
    one_line_error(run("solve", str(mission_file), "--stack", str(stack)), str(stack),
                   "solver.dominanse", "did you mean 'dominance'")


def test_bound_on_a_solver_without_one(tmp_path, mission_file):
    stack = write(tmp_path / "s.toml",
                  'problem = "itinerary"\n[solver]\nname = "dp"\n[bound]\nname = "zeta"\n')
    one_line_error(run("solve", str(mission_file), "--stack", str(stack)), "takes no bound")


def test_bad_time_limit(mission_file):
    done = run("solve", str(mission_file), "--time-limit", "-3")
    assert done.returncode == 2 and "positive" in done.stderr


def test_infeasible_mission_reports_the_reason(tmp_path):
    graph = {"directed": True, "nodes": [{"id": 1}, {"id": 2}, {"id": 3}],
             "links": [{"source": 1, "target": 2, "weight": 1},
                       {"source": 3, "target": 2, "weight": 1}]}
    path = write(tmp_path / "m.json", {"graph": graph, "start": 1, "dest": 2, "mandatory": [3]})
    done = run("solve", str(path), "--json")
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["status"] == "infeasible"
    assert "3" in result["message"]


def test_integer_and_string_ids_are_different_nodes(tmp_path):
    graph = {"directed": False, "nodes": [{"id": 1}, {"id": 2}],
             "links": [{"source": 1, "target": 2, "weight": 1}]}
    path = write(tmp_path / "m.json", {"graph": graph, "start": "1", "dest": 2, "mandatory": []})
    one_line_error(run("solve", str(path)), "start", "integer")


def test_a_backend_of_the_wrong_kind_is_refused(tmp_path, mission_file):
    stack = write(tmp_path / "s.toml",
                  'problem = "itinerary"\n[solver]\nname = "flow"\n[backend]\nname = "stn"\n')
    one_line_error(run("solve", str(mission_file), "--stack", str(stack)),
                   "needs a backend with milp", "'stn' lacks", "highs")
