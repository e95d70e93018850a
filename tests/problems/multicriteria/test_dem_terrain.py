"""The multi-criteria problem on real terrain (thesis §5.2.1: the planner reads an edge's
distance and maximum slope): terrains from an elevation model, from a terrain JSON of
``maneuver import`` and from a road map's OSM tags; a mission solved and driven on one;
``bench multicriteria --terrain`` and ``generate multicriteria --terrain`` on a .tif."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from maneuver.errors import InputError
from maneuver.problems.itinerary.maps.examples import example_map
from maneuver.problems.itinerary.maps.loading import read_map
from maneuver.problems.itinerary.maps.mapgraph import MapGraph
from maneuver.problems.itinerary.model import Graph
from maneuver.problems.multicriteria.map_terrain import (
    ROUGHNESS_OF_SMOOTHNESS,
    load_terrain,
    terrain_from_map,
)
from maneuver.problems.multicriteria.model import (
    MulticriteriaMission,
    read_multicriteria_mission,
)
from maneuver.problems.multicriteria.simulator import drive
from maneuver.problems.multicriteria.terrain import (
    COVERS,
    SURFACES,
    draw_traits,
    read_terrain,
    terrain_from_node_link,
    trait_rng,
)
from maneuver.problems.multicriteria.weather import Weather
from maneuver.stack import load_stack

DEM = example_map("fort-worth-dem.tif")  # shipped with the package



@pytest.fixture(scope="module")
def dem_map() -> MapGraph:
    return read_map(DEM, weight="length", step=40)


def test_a_dem_terrain_reads_the_maps_slopes_and_lengths(dem_map: MapGraph) -> None:
    terrain = terrain_from_map(dem_map, seed=3)
    assert terrain.graph.m == dem_map.graph.m > 0
    assert np.array_equal(terrain.max_slope, dem_map.edge_data["max_slope"])
    assert np.allclose(terrain.distance, dem_map.edge_data["length"])
    assert np.array_equal(terrain.graph.edge_tails, dem_map.graph.edge_tails)
    drawn = draw_traits(terrain.graph.m, trait_rng(3))  # no tags: every trait drawn
    for name in ("surface", "cover", "roughness"):
        assert np.array_equal(getattr(terrain, name), drawn[name])
    same = load_terrain(DEM, 3, step=40)
    assert np.array_equal(same.max_slope, terrain.max_slope)


def test_an_imported_terrain_json_reads_back_the_same(dem_map, run_cli, tmp_path) -> None:
    out = tmp_path / "t.json"
    assert run_cli(["import", str(DEM), str(out), "--step", "40"]) == 0
    edge = json.loads(out.read_text())["edges"][0]
    assert {"weight", "length", "gain", "loss", "max_slope"} <= set(edge)
    from_file, from_map = read_terrain(out, 5), terrain_from_map(dem_map, 5)
    assert np.array_equal(from_file.max_slope, from_map.max_slope)
    assert np.allclose(from_file.distance, from_map.distance)
    assert np.array_equal(from_file.surface, from_map.surface)


def test_a_time_priced_terrain_json_plans_on_its_lengths(run_cli, tmp_path) -> None:
    out = tmp_path / "time.json"
    assert run_cli(["import", str(DEM), str(out), "--step", "40", "--cost", "time"]) == 0
    data = json.loads(out.read_text())
    terrain = terrain_from_node_link(data, 0)
    lengths = {(e["source"], e["target"]): e["length"] for e in data["edges"]}
    ids = terrain.graph.node_ids
    for k, (t, h) in enumerate(zip(terrain.graph.edge_tails, terrain.graph.edge_heads,
                                   strict=True)):
        key = (ids[t], ids[h]) if (ids[t], ids[h]) in lengths else (ids[h], ids[t])
        assert terrain.distance[k] == pytest.approx(lengths[key])


def test_a_directed_energy_map_is_refused() -> None:
    energy = read_map(DEM, weight="energy", step=40)
    with pytest.raises(InputError, match=r"undirected.*cost length or time"):
        terrain_from_map(energy, 0)
    with pytest.raises(InputError, match="undirected"):
        terrain_from_node_link({"directed": True, "nodes": [], "edges": []}, 0)


def _osm_map() -> MapGraph:
    """Seven edges of a path graph with OSM track tags ("" where absent)."""
    graph = Graph.from_edges(None, [(i, i + 1, 100.0 + i) for i in range(7)])
    tags = {
        "highway": ["track"] * 5 + ["residential", ""],
        "tracktype": ["grade1", "grade2", "grade3", "grade4", "grade5", "", "grade1"],
        "surface": ["", "", "", "", "", "asphalt", "mud"],
        "smoothness": ["excellent", "", "bad", "horrible", "impassable", "good",
                       "not-a-value"],
    }
    data = {name: np.array(values) for name, values in tags.items()}
    data["width"] = np.array([3.0, np.nan, 2.5, np.nan, 2.0, 6.0, np.nan])
    data["max_slope"] = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0])
    data["length"] = np.array([110.0, 120.0, 130.0, 140.0, 150.0, 160.0, 170.0])
    return MapGraph(graph=graph, weight="time", edge_data=data)


def test_osm_tags_give_the_surface_and_the_roughness() -> None:
    terrain = terrain_from_map(_osm_map(), seed=1)
    surfaces = [SURFACES[int(s)] for s in terrain.surface]
    # tracktype grades, then surface over the grade (asphalt, mud over grade1)
    assert surfaces == ["paved", "gravel", "dirt", "clay", "clay", "paved", "clay"]
    drawn = draw_traits(7, trait_rng(1))
    expected = [ROUGHNESS_OF_SMOOTHNESS["excellent"], drawn["roughness"][1],
                ROUGHNESS_OF_SMOOTHNESS["bad"], ROUGHNESS_OF_SMOOTHNESS["horrible"], 1.0,
                ROUGHNESS_OF_SMOOTHNESS["good"], drawn["roughness"][6]]
    assert terrain.roughness.tolist() == pytest.approx(expected)
    assert np.array_equal(terrain.cover, drawn["cover"])  # no map says the cover
    assert terrain.max_slope.tolist() == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
    assert terrain.distance.tolist() == [110.0, 120.0, 130.0, 140.0, 150.0, 160.0, 170.0]


def test_an_untagged_edge_keeps_its_drawn_surface_and_a_map_needs_slopes() -> None:
    graph_map = _osm_map()
    graph_map.edge_data["surface"][:] = "cobblestone:flattened"
    graph_map.edge_data["tracktype"][:] = ""
    terrain = terrain_from_map(graph_map, seed=2)
    assert np.array_equal(terrain.surface, draw_traits(7, trait_rng(2))["surface"])
    del graph_map.edge_data["max_slope"]
    with pytest.raises(InputError, match="no max_slope"):
        terrain_from_map(graph_map, 0)
    graph_map.edge_data["max_slope"] = np.array([1.0, np.nan, 1, 1, 1, 1, 1])
    with pytest.raises(InputError, match="edge 1-2: expected a maximum slope"):
        terrain_from_map(graph_map, 0)


def test_a_mission_on_the_dem_solves_and_drives(dem_map, mc_host) -> None:
    terrain = terrain_from_map(dem_map, seed=0)
    graph = terrain.graph
    start = graph.node_ids[0]
    near = [graph.node_ids[int(v)] for v in graph.out_indices[:3]]
    dest, mandatory = near[-1], near[:1]
    weather = Weather(rain=8, fog=6, wind=7)
    mission = MulticriteriaMission.create(terrain, weather, start, dest, mandatory)
    result = load_stack("multicriteria", host=mc_host).solve(mission)
    assert str(result.status) == "optimal"
    path = result.solution["path"]
    assert path[0] == start and path[-1] == dest and set(mandatory) <= set(path)
    report = drive(terrain, path, weather, 7)
    assert len(report.traversals) == len(path) - 1
    assert report.distance == pytest.approx(result.objectives["distance"])


def test_generate_on_a_dem_writes_its_terrain_beside_the_missions(run_cli, tmp_path):
    out = tmp_path / "missions"
    assert run_cli(["generate", "multicriteria", "--terrain", str(DEM), "--nodes", "20",
                    "--count", "2", "--mandatory", "2", "-o", str(out)]) == 0
    mission = read_multicriteria_mission(out / "mission-00001.json")
    assert np.array_equal(mission.terrain.max_slope, load_terrain(DEM, 0, nodes=20).max_slope)
    assert {SURFACES[int(s)] for s in mission.terrain.surface} <= set(SURFACES)
    assert {COVERS[int(c)] for c in mission.terrain.cover} <= set(COVERS)


def test_bench_on_a_dem_runs_end_to_end(run_cli, tmp_path, capsys) -> None:
    pytest.importorskip("torch", reason="needs the 'learn' extra")
    out = tmp_path / "bench"
    assert run_cli(["bench", "multicriteria", "--terrain", str(DEM), "--nodes", "16",
                    "--instances", "4", "--per-class", "1", "--train-batches", "2",
                    "--fronts", "0", "--time-limit", "20", "--out", str(out)]) == 0
    with open(out / "multicriteria.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 6
    assert {row["terrain"] for row in rows} == {"fort-worth-dem-nodes16-seed0"}
    assert all(float(row["distance"]) > 0 for row in rows)
    assert "fort-worth-dem-nodes16-seed0 (16 nodes)" in capsys.readouterr().out


@pytest.mark.parametrize("options", [
    ["--terrain", "no-such-dem.tif", "--nodes", "16"],
    ["--terrain", str(DEM)],
    ["--terrain", str(DEM), "--nodes", "16", "--step", "40"],
    ["--terrain", str(DEM), "--nodes", "16", "--graph", "t.json"],
])
def test_a_bad_terrain_is_one_line_and_exit_2(run_cli, tmp_path, capsys, options):
    code = run_cli(["bench", "multicriteria", *options, "--out", str(tmp_path / "o")])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--" in err
