"""Pictures of a walk on a real elevation model (the shipped fort-worth-dem.tif): the
relief under the graph, the slope colours and their colour bar, the elevation profile,
and GeoJSON positions with their heights."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib", reason="pictures need matplotlib (the plot extra)")
pytest.importorskip("rasterio", reason="elevation models need the terrain extra")

from matplotlib.image import imread

from maneuver.budget import Budget
from maneuver.cli.main import main
from maneuver.problems.itinerary.maps import read_map
from maneuver.problems.itinerary.maps.examples import example_map
from maneuver.problems.itinerary.maps.missions import mission_on_map
from maneuver.problems.itinerary.pictures.geojson import itinerary_geojson
from maneuver.problems.itinerary.pictures.plot import draw_itinerary, save_drawing
from maneuver.problems.itinerary.pictures.terrain import map_terrain, walk_terrain
from maneuver.stack import load_stack

DEM = example_map("fort-worth-dem.tif")  # shipped with the package
POINTS = {"start": [-97.47, 32.53], "dest": [-97.19, 32.81],
          "mandatory": [[-97.40, 32.60], [-97.30, 32.70]]}



@pytest.fixture(scope="module")
def solved():
    """The lattice of every 8th cell, the mission of POINTS on it, and its optimum."""
    mapped = read_map(DEM, step=8)
    mission = mission_on_map(mapped, POINTS, "points")
    result = load_stack("itinerary/default").solve(mission, Budget(time_limit=30))
    assert result.status == "optimal"
    return mapped, mission, result


def _background(path: Path, drawing) -> tuple[int, float]:
    """Distinct grey levels, and the share of near-white pixels, in the map panel's
    north-west and south-east thirds (away from the walk's diagonal)."""
    image = imread(path)[..., :3]
    box = drawing.map_axis.get_window_extent()
    height = image.shape[0]
    top, bottom = int(height - box.y1) + 5, int(height - box.y0) - 5
    left, right = int(box.x0) + 5, int(box.x1) - 5
    panel = image[top:bottom, left:right]
    rows, cols = panel.shape[0] // 3, panel.shape[1] // 3
    pixels = np.concatenate([panel[:rows, :cols].reshape(-1, 3),
                             panel[-rows:, -cols:].reshape(-1, 3)])
    levels = len(np.unique((pixels * 255).round().astype(int), axis=0))
    return levels, float(np.mean(pixels.min(axis=1) > 0.97))


def test_the_dem_relief_slope_colours_and_profile_are_drawn(solved, tmp_path):
    mapped, mission, result = solved
    terrain = map_terrain(mapped, mission.graph, map_path=DEM)
    assert terrain.relief is not None and terrain.relief.source == "elevation model"
    drawing = draw_itinerary(mission, result, terrain=terrain)
    save_drawing(drawing, tmp_path / "relief.png")
    plain = draw_itinerary(mission, result)
    save_drawing(plain, tmp_path / "plain.png")
    assert drawing.profile_axis is not None and drawing.colour_axis is not None
    assert len(drawing.figure.axes) == 3 and len(plain.figure.axes) == 1
    assert "slope" in drawing.colour_axis.get_ylabel()
    assert drawing.profile_axis.get_xlabel().startswith("distance")
    assert "elevation" in drawing.profile_axis.get_ylabel()
    (levels, white), (_, plain_white) = (
        _background(tmp_path / name, d)
        for name, d in (("relief.png", drawing), ("plain.png", plain)))
    assert levels > 100 and white < 0.05 < 0.5 < plain_white, (levels, white, plain_white)
    # the profile runs along the walk: its x are the 3-D lengths summed, its y the heights
    line = next(li for li in drawing.profile_axis.get_lines() if li.get_gid() == "profile")
    along = walk_terrain(mission.graph, drawing.walk, terrain)
    heights = mapped.node_data["elevation"][list(drawing.walk.path)]
    assert line.get_ydata() == pytest.approx(heights)
    assert line.get_xdata()[-1] == pytest.approx(along.lengths.sum() / 1000)


def test_contours_and_a_relief_from_the_nodes_alone(solved):
    mapped, mission, result = solved
    terrain = map_terrain(mapped, mission.graph)  # no raster: interpolated from the nodes
    assert terrain.relief.source == "node elevations"
    drawing = draw_itinerary(mission, result, terrain=terrain, contours=True)
    gids = {child.get_gid() for child in drawing.map_axis.get_children()}
    assert {"relief", "contours", "walk-slopes"} <= gids


def test_the_geojson_carries_the_heights_and_the_walks_slopes(solved):
    mapped, mission, result = solved
    terrain = map_terrain(mapped, mission.graph, relief=False)
    data = itinerary_geojson(mission, result, terrain=terrain)
    walk = data["features"][0]
    coordinates = walk["geometry"]["coordinates"]
    index = mission.graph.index
    heights = mapped.node_data["elevation"]
    assert all(len(c) == 3 for c in coordinates)
    assert [c[2] for c in coordinates] == pytest.approx(
        [heights[index[node]] for node in walk["properties"]["node_ids"]])
    props = walk["properties"]
    steps = list(zip(walk["properties"]["node_ids"], walk["properties"]["node_ids"][1:],
                     strict=False))
    assert props["max_slope"] > 0 and props["gain"] > 0 and props["loss"] > 0
    # the heights fall from the start to the destination by the loss less the gain
    drop = heights[index[steps[0][0]]] - heights[index[steps[-1][1]]]
    assert props["loss"] - props["gain"] == pytest.approx(drop, abs=0.01)
    plain = itinerary_geojson(mission, result)["features"][0]["geometry"]["coordinates"]
    assert all(len(c) == 2 for c in plain)


def test_solve_plot_and_geojson_of_an_imported_terrain_file(tmp_path, capsys):
    graph_file, instance = tmp_path / "t8.json", tmp_path / "points.json"
    assert main(["import", str(DEM), str(graph_file), "--step", "8"]) == 0
    instance.write_text(json.dumps(POINTS))
    assert main(["solve", str(graph_file), str(instance), "--plot", str(tmp_path / "w.png"),
                 "--geojson", str(tmp_path / "w.geojson")]) == 0
    data = json.loads((tmp_path / "w.geojson").read_text())
    assert len(data["features"][0]["geometry"]["coordinates"][0]) == 3
    assert "max_slope" in data["features"][0]["properties"]
    assert imread(tmp_path / "w.png").shape[1] > 1000  # the profile panel beside the map
    capsys.readouterr()
    assert main(["solve", str(graph_file), str(instance), "--plot", str(tmp_path / "d.png"),
                 "--dem", str(tmp_path / "none.tif")]) == 2
    assert "none.tif" in capsys.readouterr().err
