"""``maneuver solve GRAPH INSTANCE`` on maps: ``--weight``, points snapped to nodes
(reported in the answer), TNTP zone centroids kept out of the path, and the problem
options refused where a problem does not take them."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.io import write_graph
from maneuver.problems.itinerary.map_missions import read_map_mission
from maneuver.stack import load_stack

MAPS = Path(__file__).resolve().parents[3] / ".." / "shared" / "maps"


def _solve(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "maneuver.cli.main", "solve", *args],
                          capture_output=True, text=True, check=False)


def test_points_snap_to_the_nearest_node_and_are_reported(tmp_path):
    graph = generators.terrain_graph(40, seed=3)
    graph_file = tmp_path / "g.json"
    write_graph(graph, graph_file)
    ids = graph.node_ids
    target = graph.positions[7] + np.array([3.0, 4.0])  # 5 units from node 7
    nearest = int(np.argmin(np.linalg.norm(graph.positions - target, axis=1)))
    instance = tmp_path / "i.json"
    instance.write_text(json.dumps({"start": ids[0], "dest": list(graph.positions[1]),
                                    "mandatory": [target.tolist(), ids[9]]}))
    done = _solve(str(graph_file), str(instance), "--json")
    assert done.returncode == 0, done.stderr
    answer = json.loads(done.stdout)
    snapped = answer["stats"]["snapped"]
    assert snapped["dest"]["node"] == ids[1] and snapped["dest"]["distance"] == 0
    (entry,) = snapped["mandatory"]
    assert entry["node"] == ids[nearest]
    assert entry["distance"] == pytest.approx(np.linalg.norm(graph.positions[nearest]
                                                             - target))
    assert ids[nearest] in answer["solution"]["path"]
    text = _solve(str(graph_file), str(instance))
    assert "snapped: mandatory[0]" in text.stdout


def test_points_on_a_graph_without_positions_are_refused(tmp_path):
    graph = generators.random_connected_graph(10, 0.3, seed=1)
    graph_file = tmp_path / "g.json"
    write_graph(graph, graph_file)
    instance = tmp_path / "i.json"
    instance.write_text(json.dumps({"start": 0, "dest": 1, "mandatory": [[0.5, 0.5]]}))
    done = _solve(str(graph_file), str(instance))
    assert done.returncode == 2
    assert "positions" in done.stderr and "mandatory[0]" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1


def test_weight_on_a_mission_file_and_problem_options_elsewhere_are_refused(tmp_path):
    from maneuver.problems.itinerary.cli import example_mission_path

    done = _solve(str(example_mission_path()), "--weight", "length")
    assert done.returncode == 2 and "--weight" in done.stderr
    dtnu = Path(__file__).resolve().parents[3] / "problems" / "dtnu" / "examples"
    example = sorted(dtnu.glob("*.json"))[0]
    done = _solve(str(example), "--plot", str(tmp_path / "x.png"))
    assert done.returncode == 2 and "--plot" in done.stderr and "dtnu" in done.stderr
    assert not (tmp_path / "x.png").exists()


@pytest.mark.skipif(not (MAPS / "west-oakland.graphml").is_file(),
                    reason="../shared/maps (OSMnx test data) is not beside the repository")
def test_west_oakland_with_a_lon_lat_point(tmp_path):
    instance = tmp_path / "i.json"
    instance.write_text(json.dumps({"start": 1556168716, "dest": 53027357,
                                    "mandatory": [[-122.2822, 37.8145], 53055515]}))
    mission = read_map_mission(MAPS / "west-oakland.graphml", instance, weight="length")
    assert mission.snapped["mandatory"][0]["node"] == 429454715
    assert 800 < mission.snapped["mandatory"][0]["distance_m"] < 860
    result = load_stack("itinerary/dp").solve(mission)
    assert str(result.status) == "optimal"
    assert result.stats["snapped"] == mission.snapped


@pytest.mark.skipif(not (MAPS / "Anaheim_net.tntp").is_file(),
                    reason="../shared/maps (TNTP networks) is not beside the repository")
def test_tntp_centroids_are_not_passed_through(tmp_path):
    instance = tmp_path / "i.json"
    # two zone centroids as the ends, thru nodes to visit
    instance.write_text(json.dumps({"start": 1, "dest": 2, "mandatory": [100, 200, 300]}))
    mission = read_map_mission(MAPS / "Anaheim_net.tntp", instance)
    centroids = set(range(1, 39))
    assert set(mission.constraints.excluded_nodes) == centroids - {1, 2}
    result = load_stack("itinerary/default").solve(mission)
    assert str(result.status) == "optimal"
    inner = result.solution["path"][1:-1]
    assert not centroids & set(inner)
    free = load_stack("itinerary/default").solve(
        type(mission).create(mission.graph, 1, 2, [100, 200, 300]))
    assert free.objective <= result.objective
    assert all(b in mission.graph for b in itertools.chain(result.solution["path"]))


@pytest.mark.skipif(not (MAPS / "bavaria-extract.graphml").is_file(),
                    reason="../shared/maps (OSMnx test data) is not beside the repository")
def test_maneuver_import_then_solve(tmp_path):
    out = tmp_path / "bavaria.json"
    done = subprocess.run([sys.executable, "-m", "maneuver.cli.main", "import",
                           str(MAPS / "bavaria-extract.graphml"), str(out)],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert "21 nodes" in done.stdout and "length" in done.stdout
    from maneuver.problems.itinerary.maps import read_map

    direct = read_map(MAPS / "bavaria-extract.graphml")
    imported = read_map(out)
    assert imported.graph == direct.graph and imported.geographic
    ids = direct.graph.node_ids
    instance = tmp_path / "i.json"
    instance.write_text(json.dumps({"start": ids[0], "dest": ids[5], "mandatory": [ids[9]]}))
    first = json.loads(_solve(str(out), str(instance), "--json").stdout)
    second = json.loads(_solve(str(MAPS / "bavaria-extract.graphml"), str(instance),
                               "--json", "--weight", "length").stdout)
    assert first["solution"] == second["solution"]
