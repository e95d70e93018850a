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
from maneuver.problems.itinerary.formats.io import write_graph
from maneuver.problems.itinerary.maps import example_map, read_map
from maneuver.problems.itinerary.maps.missions import read_map_mission
from maneuver.stack import load_stack

#: The TNTP networks (academic research only) are not shipped: they lie in the
#: project's shared data folder beside the repository.
MAPS = Path(__file__).resolve().parents[3] / ".." / "shared" / "maps"
OAKLAND = example_map("west-oakland.graphml")
BAVARIA = example_map("bavaria-extract.graphml")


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


def test_west_oakland_with_a_lon_lat_point(tmp_path):
    instance = tmp_path / "i.json"
    instance.write_text(json.dumps({"start": 1556168716, "dest": 53027357,
                                    "mandatory": [[-122.2822, 37.8145], 53055515]}))
    mission = read_map_mission(OAKLAND, instance, weight="length")
    snapped = mission.origin["snapped"]
    assert snapped["mandatory"][0]["node"] == 429454715
    assert 800 < snapped["mandatory"][0]["distance_m"] < 860
    assert mission.origin["map"]["parallel_edges_dropped"] == 7
    result = load_stack("itinerary/dp").solve(mission)
    assert str(result.status) == "optimal"
    assert result.stats["snapped"] == snapped
    assert result.stats["map"]["weight"] == "length"


@pytest.mark.skipif(not (MAPS / "Anaheim_net.tntp").is_file(),
                    reason="Anaheim_net.tntp (a TNTP network, academic use only, not "
                           "shipped) is not in ../shared/maps beside the repository")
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


def test_maneuver_import_then_solve(tmp_path):
    out = tmp_path / "bavaria.json"
    done = subprocess.run([sys.executable, "-m", "maneuver.cli.main", "import",
                           str(BAVARIA), str(out)],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert "21 nodes" in done.stdout and "length" in done.stdout
    direct = read_map(BAVARIA)
    imported = read_map(out)
    assert imported.graph == direct.graph and imported.geographic
    ids = direct.graph.node_ids
    instance = tmp_path / "i.json"
    instance.write_text(json.dumps({"start": ids[0], "dest": ids[5], "mandatory": [ids[9]]}))
    first = json.loads(_solve(str(out), str(instance), "--json").stdout)
    second = json.loads(_solve(str(BAVARIA), str(instance),
                               "--json", "--weight", "length").stdout)
    assert first["solution"] == second["solution"]


def test_solve_writes_the_picture_and_geojson_or_refuses_before_solving(tmp_path):
    from maneuver.problems.itinerary.cli import example_mission_path

    mission = str(example_mission_path())
    png, geo = tmp_path / "it.png", tmp_path / "it.geojson"
    done = _solve(mission, "--plot", str(png), "--geojson", str(geo), "--json")
    assert done.returncode == 0, done.stderr
    answer = json.loads(done.stdout)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    feature = json.loads(geo.read_text())["features"][0]
    assert feature["properties"]["node_ids"] == answer["solution"]["path"]
    refused = _solve(mission, "--plot", str(tmp_path / "it.jpg"))
    assert refused.returncode == 2 and ".jpg" in refused.stderr and refused.stdout == ""
    missing = _solve(mission, "--geojson", str(tmp_path / "nowhere" / "x.geojson"))
    assert missing.returncode == 2 and "--geojson" in missing.stderr


def test_multicriteria_solve_draws_the_front_beside_the_map(tmp_path):
    pytest.importorskip("torch")
    import matplotlib.image

    path = tmp_path / "m.json"
    path.write_text(json.dumps({"terrain": {"generate": {"nodes": 40, "seed": 0,
                                                         "side": 4000}},
                                "weather": {"rain": 8, "fog": 7, "wind": 8},
                                "start": 0, "dest": 5, "mandatory": [12, 30]}))
    single, front = tmp_path / "pco.png", tmp_path / "front.png"
    assert _solve(str(path), "--plot", str(single)).returncode == 0
    done = _solve(str(path), "--stack", "multicriteria/pareto", "--plot", str(front),
                  "--json")
    assert done.returncode == 0, done.stderr
    assert len(json.loads(done.stdout)["pareto"]) == 4  # a front worth drawing
    assert (matplotlib.image.imread(front).shape[1]
            > matplotlib.image.imread(single).shape[1])  # a second panel: the front


@pytest.mark.parametrize("geographic", [False, True])
def test_a_self_contained_mission_snaps_points_as_a_separate_graph_does(tmp_path, geographic):
    from maneuver.problems.itinerary.formats.graph_formats import graph_to_node_link
    from maneuver.problems.itinerary.formats.io import read_mission

    graph = generators.terrain_graph(30, seed=5)
    if geographic:  # scale into lon/lat degrees
        graph = type(graph).from_arrays(graph.node_ids, graph.edge_tails, graph.edge_heads,
                                        graph.edge_weights, positions=graph.positions / 100)
    node_link = graph_to_node_link(graph)
    node_link.setdefault("graph", {})["geographic"] = geographic
    points = {"start": (graph.positions[2] + 0.01).tolist(), "dest": graph.node_ids[5],
              "mandatory": [(graph.positions[8] - 0.01).tolist(), graph.node_ids[11]]}
    graph_file, instance, mission_file = (tmp_path / n for n in ("g.json", "i.json", "m.json"))
    graph_file.write_text(json.dumps(node_link))
    instance.write_text(json.dumps(points))
    mission_file.write_text(json.dumps({"graph": node_link, **points}))
    separate = read_map_mission(graph_file, instance)
    inside = read_mission(mission_file)
    assert (inside.start, inside.dest, inside.mandatory) == (
        separate.start, separate.dest, separate.mandatory)
    assert inside.origin["snapped"] == separate.origin["snapped"]
    assert inside.start == graph.node_ids[2]
    if not geographic:  # the CLI reports the snapping of a mission file too
        done = _solve(str(mission_file))
        assert done.returncode == 0, done.stderr
        assert "snapped: start" in done.stdout


def test_a_self_contained_mission_out_of_lon_lat_range_blames_the_graph(tmp_path):
    from maneuver.errors import InputError
    from maneuver.problems.itinerary.formats.io import read_mission

    node_link = {"directed": False, "graph": {"geographic": True},
                 "nodes": [{"id": 1, "pos": [10, 45]}, {"id": 2, "pos": [10, 148]}],
                 "links": [{"source": 1, "target": 2, "weight": 1}]}
    path = tmp_path / "m.json"
    path.write_text(json.dumps({"graph": node_link, "start": [10, 45], "dest": 2,
                                "mandatory": []}))
    with pytest.raises(InputError, match=r"field 'graph\.nodes\[1\]\.pos\[1\]'.*got 148"):
        read_mission(path)
