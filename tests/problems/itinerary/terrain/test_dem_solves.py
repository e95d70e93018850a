"""Missions on elevation-model graphs: every exact stack agrees with brute force, on a
lattice and on a sampled graph; ``maneuver import`` and ``maneuver solve`` on a DEM."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
import scipy.sparse.csgraph

from maneuver.budget import Budget
from maneuver.cli.main import main
from maneuver.problems.itinerary.maps import example_map, read_map
from maneuver.problems.itinerary.maps.missions import mission_on_map
from maneuver.result import Status
from maneuver.stack import load_stack
from maneuver.testing import assert_same_optimum, exact_stacks

pytest.importorskip("rasterio")
DEM = example_map("fort-worth-dem.tif")
BOX = [-97.40, 32.60, -97.36, 32.64]
POINTS = [[-97.398, 32.602], [-97.362, 32.638], [-97.39, 32.63], [-97.37, 32.61],
          [-97.38, 32.62], [-97.395, 32.615], [-97.365, 32.625]]


def brute_force(mapped, mission) -> float:
    """The optimum by enumerating every order of the mandatory nodes over scipy's
    shortest paths (independent of maneuver's solvers)."""
    graph = mapped.graph
    terminals = [mission.start, *mission.mandatory, mission.dest]
    rows = scipy.sparse.csgraph.dijkstra(graph.adjacency_matrix(), directed=graph.directed,
                                         indices=[graph.index[v] for v in terminals])
    column = {v: graph.index[v] for v in terminals}
    best = np.inf
    middle = range(1, len(terminals) - 1)
    for order in itertools.permutations(middle):
        walk = [0, *order, len(terminals) - 1]
        cost = sum(rows[a, column[terminals[b]]] for a, b in itertools.pairwise(walk))
        best = min(best, cost)
    return float(best)


@pytest.mark.parametrize("options", [{"bbox": BOX}, {"bbox": BOX, "weight": "energy"},
                                     {"nodes": 120, "seed": 1, "bbox": BOX}])
def test_every_exact_stack_finds_the_brute_force_optimum(pm, options):
    mapped = read_map(DEM, **options)
    data = {"start": POINTS[0], "dest": POINTS[1], "mandatory": POINTS[2:]}
    mission = mission_on_map(mapped, data)
    reference = brute_force(mapped, mission)
    objectives = {"brute_force": reference}
    for name in ["itinerary", *exact_stacks(pm, "itinerary")]:
        if "flow" in name:
            continue  # the flow models price every arc: see the small lattice below
        try:
            stack = load_stack(name, host=pm)
        except Exception as error:  # a stack whose extra is missing here
            pytest.skip(f"{name}: {error}")
        result = stack.solve(mission, Budget(time_limit=60))
        assert result.status is Status.OPTIMAL, (name, result.message)
        objectives[name] = result.objective
    assert_same_optimum(objectives, context=str(options))


def test_the_flow_models_on_a_small_lattice(pm):
    """The flow models (every arc priced) on a coarse lattice, against brute force."""
    mapped = read_map(DEM, bbox=BOX, step=6)
    mission = mission_on_map(mapped, {"start": POINTS[0], "dest": POINTS[1],
                                      "mandatory": POINTS[2:5]})
    reference = brute_force(mapped, mission)
    flows = [name for name in exact_stacks(pm, "itinerary") if "flow" in name]
    assert "itinerary/flow" in flows
    for name in flows:
        result = load_stack(name, host=pm).solve(mission, Budget(time_limit=60))
        assert result.status is Status.OPTIMAL, (name, result.message)
        assert result.objective == pytest.approx(reference, rel=1e-9), name


def test_import_then_solve_gives_the_optimum_of_the_raster(tmp_path, capsys):
    out = tmp_path / "t.json"
    argv = ["import", str(DEM), str(out), "--bbox", *map(str, BOX), "--max-slope", "4"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "lon/lat positions" in captured.out and "lattice edges" in captured.err
    meta = json.loads(out.read_text())["graph"]
    assert meta["terrain"]["kind"] == "lattice" and meta["terrain"]["max_slope"] == 4
    instance = tmp_path / "instance.json"
    instance.write_text(json.dumps({"start": POINTS[0], "dest": POINTS[1],
                                    "mandatory": POINTS[2:]}))
    assert main(["solve", str(out), str(instance), "--json"]) == 0
    from_file = json.loads(capsys.readouterr().out)
    assert main(["solve", str(DEM), str(instance), "--json"]) == 0
    from_raster = json.loads(capsys.readouterr().out)
    mapped = read_map(DEM, bbox=BOX, max_slope=4)
    reference = brute_force(mapped, mission_on_map(mapped, json.loads(instance.read_text())))
    assert from_file["status"] == "optimal"
    assert from_file["objective"] == pytest.approx(reference, rel=1e-9)
    # the raster read whole has more edges (no slope limit, no window): never worse
    assert from_raster["objective"] <= from_file["objective"] + 1e-6


@pytest.mark.parametrize(("argv", "fragments"), [
    (["--step", "0"], ("step", "0")),
    (["--max-slope", "95"], ("max_slope", "95")),
    (["--bbox", "0", "0", "1", "1"], ("bbox",)),
    (["--cost", "energy", "--undirected"], ("directed",)),
    (["--speed", "-3", "--cost", "time"], ("--speed", "-3")),
    (["--nodes", "2"], ("nodes", "2")),
])
def test_bad_import_options_are_one_line(tmp_path, argv, fragments, one_line_error):
    assert main(["import", str(DEM), str(tmp_path / "t.json"), *argv]) == 2
    one_line_error(str(DEM), *fragments)


def test_terrain_options_on_a_road_map_are_refused(tmp_path, one_line_error):
    src = example_map("west-oakland.graphml")
    assert main(["import", str(src), str(tmp_path / "t.json"), "--step", "2"]) == 2
    one_line_error("--step", "elevation model")
