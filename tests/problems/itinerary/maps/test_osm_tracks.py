"""OSM tracks as off-road edges: their tags, ``--network off-road``, and the slopes of a
DEM beside the map (``--dem``), through ``read_map``, ``maneuver import`` and back."""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest

from maneuver.errors import InputError
from maneuver.problems.itinerary.maps import example_map, import_cli, read_map
from maneuver.problems.itinerary.maps.osm_tags import (
    OFF_ROAD_HIGHWAYS,
    parse_width,
    tag_value,
)

pytest.importorskip("osmnx", reason="OSM XML needs osmnx (the 'osm' extra)")
rasterio = pytest.importorskip("rasterio", reason="a DEM needs rasterio (the 'terrain' extra)")

from maneuver.problems.itinerary.terrain.elevation import geodesic_m  # noqa: E402

BAVARIA = example_map("bavaria-extract.osm")
#: The plane under the extract: 10 m per 100 m eastward, from BASE metres at WEST.
WEST, SOUTH, EAST, NORTH, CELL = 10.066, 48.134, 10.073, 48.138, 5e-5
BASE, RISE = 100.0, 0.1
EAST_M_PER_DEG = float(geodesic_m(WEST, 48.136, WEST + 0.001, 48.136)) / 0.001


def parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="maneuver import")
    import_cli.add_arguments(parser)
    return parser.parse_args(list(argv))


def plane(lon: np.ndarray) -> np.ndarray:
    return BASE + RISE * (np.asarray(lon) - WEST) * EAST_M_PER_DEG


def write_dem(path: Path, hole: tuple[float, float] | None = None) -> Path:
    """A GeoTIFF (EPSG:4326) of the plane, with a nodata square of 3 x 3 cells centred
    on ``hole`` (lon, lat)."""
    from rasterio.transform import Affine

    cols, rows = round((EAST - WEST) / CELL), round((NORTH - SOUTH) / CELL)
    lons = WEST + (np.arange(cols) + 0.5) * CELL
    heights = np.tile(plane(lons), (rows, 1)).astype(np.float32)
    if hole is not None:
        col, row = int((hole[0] - WEST) / CELL), int((NORTH - hole[1]) / CELL)
        heights[row - 1:row + 2, col - 1:col + 2] = -9999.0
    with rasterio.open(path, "w", driver="GTiff", height=rows, width=cols, count=1,
                       dtype="float32", crs="EPSG:4326", nodata=-9999.0,
                       transform=Affine(CELL, 0.0, WEST, 0.0, -CELL, NORTH)) as dataset:
        dataset.write(heights, 1)
    return path


@pytest.fixture(scope="module")
def bavaria():
    return read_map(BAVARIA)


@pytest.fixture(scope="module")
def straight():
    """The (tail, head) pairs of the extract whose edge is one straight OSM segment."""
    import osmnx

    from maneuver.problems.itinerary.maps.osm_xml import road_graph

    raw = road_graph(osmnx, BAVARIA)
    return {(u, v) for u, v, data in raw.edges(data=True) if "geometry" not in data}


def edges_of(road):
    ids, graph = road.graph.node_ids, road.graph
    return [(ids[t], ids[h]) for t, h in zip(graph.edge_tails.tolist(),
                                             graph.edge_heads.tolist(), strict=True)]


def test_both_tracks_of_the_extract_are_edges_with_their_grade(bavaria):
    tracks = {}
    for way in ElementTree.parse(BAVARIA).getroot().iter("way"):
        tags = {tag.get("k"): tag.get("v") for tag in way.iter("tag")}
        if tags.get("highway") == "track":
            refs = [int(nd.get("ref")) for nd in way.iter("nd")]
            tracks[tags["tracktype"]] = (refs[0], refs[-1])
    assert sorted(tracks) == ["grade1", "grade3"]
    found = {}
    for k, (u, v) in enumerate(edges_of(bavaria)):
        if bavaria.edge_data["highway"][k] == "track":
            found.setdefault(bavaria.edge_data["tracktype"][k], set()).add(frozenset((u, v)))
    # Each track is one way between two ends, an edge each way (OSM ways are two-way).
    assert found == {grade: {frozenset(ends)} for grade, ends in tracks.items()}
    k = edges_of(bavaria).index(tracks["grade1"])
    assert bavaria.edge_data["surface"][k] == "paved"
    assert bavaria.edge_data["smoothness"][k] == "" and math.isnan(bavaria.edge_data["width"][k])
    # The grade3 track touches no street of the clipped extract: a road island, kept.
    assert bavaria.stats["road_components"] == 2 and bavaria.stats["network"] == "all"
    assert set(bavaria.edge_data["highway"]) == {"residential", "service", "track"}


def test_off_road_keeps_only_its_kinds_of_way(bavaria):
    road = read_map(BAVARIA, network="off-road")
    kinds = list(road.edge_data["highway"])
    assert set(kinds) <= set(OFF_ROAD_HIGHWAYS) and road.stats["network"] == "off-road"
    every = list(bavaria.edge_data["highway"])
    assert kinds.count("service") == every.count("service") == 18
    assert kinds.count("track") == every.count("track") == 4
    used = set(road.graph.edge_tails.tolist()) | set(road.graph.edge_heads.tolist())
    assert used == set(range(road.graph.n))  # no node left without an edge
    assert road.graph.n < bavaria.graph.n
    graphml = read_map(example_map("bavaria-extract.graphml"), network="off-road")
    assert set(graphml.edge_data["highway"]) == {"service", "track"}


def test_tag_choices_and_widths():
    assert tag_value("tracktype", ["grade1", "grade3"]) == "grade3"
    assert tag_value("smoothness", "['good', 'bad']") == "bad"  # a list as GraphML writes it
    assert tag_value("highway", ["residential", "track"]) == "track"
    assert tag_value("highway", ["service", "unclassified"]) == "service"
    assert tag_value("surface", ["gravel", "asphalt"]) == "asphalt"
    assert tag_value("surface", None) == "" and tag_value("surface", float("nan")) == ""
    for text, metres in (("3", 3.0), ("3.5 m", 3.5), ("3.5m", 3.5), ("2,5", 2.5),
                         ("10'", 3.048), ("10 ft", 3.048), ("10'6\"", 3.2004),
                         (["4", "2.5"], 2.5), (3, 3.0)):
        assert parse_width(text) == pytest.approx(metres), text
    for text in ("2-3", "3;4", "narrow", "", None, "-1", 0):
        assert math.isnan(parse_width(text)), text


def test_a_dem_gives_every_edge_the_plane_slope(tmp_path, straight):
    road = read_map(BAVARIA, dem=write_dem(tmp_path / "plane.tif"))
    assert road.stats["edges_without_profile"] == 0 and road.weight == "length"
    positions = road.graph.positions
    assert road.node_data["elevation"] == pytest.approx(plane(positions[:, 0]), abs=2e-3)
    data = road.edge_data
    tails, heads = road.graph.edge_tails, road.graph.edge_heads
    net = RISE * (positions[heads, 0] - positions[tails, 0]) * EAST_M_PER_DEG
    assert data["gain"] - data["loss"] == pytest.approx(net, abs=5e-3)
    assert (data["max_slope"] <= math.degrees(math.atan(RISE)) + 1e-3).all()
    assert (data["length"] >= road.graph.edge_weights - 0.05).all()
    checked = 0
    for k, edge in enumerate(edges_of(road)):
        if edge not in straight:
            continue
        (lon_a, lat_a), (lon_b, lat_b) = positions[tails[k]], positions[heads[k]]
        ground = float(geodesic_m(lon_a, lat_a, lon_b, lat_b))
        rise = float(net[k])
        assert data["gain"][k] == pytest.approx(max(rise, 0.0), abs=2e-3)
        assert data["loss"][k] == pytest.approx(max(-rise, 0.0), abs=2e-3)
        assert data["length"][k] == pytest.approx(math.hypot(ground, rise), abs=2e-3)
        slope = math.degrees(math.atan(abs(rise) / ground))
        assert data["max_slope"][k] == pytest.approx(slope, abs=2e-3)
        checked += 1
    assert checked >= 10
    # An edge running close to east-west climbs at nearly atan(0.1) = 5.71 degrees.
    assert data["max_slope"].max() == pytest.approx(5.7106, abs=0.05)


def test_a_nodata_hole_leaves_its_edges_without_profile(tmp_path, bavaria, straight):
    k = next(k for k, edge in enumerate(edges_of(bavaria)) if edge in straight)
    middle = bavaria.graph.positions[[bavaria.graph.edge_tails[k],
                                      bavaria.graph.edge_heads[k]]].mean(axis=0)
    dem = write_dem(tmp_path / "hole.tif", hole=(float(middle[0]), float(middle[1])))
    road = read_map(BAVARIA, dem=dem)
    slopes = road.edge_data["max_slope"]
    missing = np.isnan(slopes)
    assert missing[k] and road.stats["edges_without_profile"] == int(missing.sum())
    assert 1 <= missing.sum() < len(slopes) // 2
    for key in ("length", "gain", "loss"):
        assert (np.isnan(road.edge_data[key]) == missing).all()
    assert road.graph == bavaria.graph  # the edge is kept: the road network is the map's
    out = tmp_path / "hole.json"
    import_cli.run(parse(str(BAVARIA), str(out), "--dem", str(dem)), None)
    back = read_map(out)
    assert (np.isnan(back.edge_data["max_slope"]) == missing).all()
    assert back.stats["terrain"]["edges_without_profile"] == int(missing.sum())


def test_the_json_round_trip_keeps_every_tag_and_number(tmp_path, capsys):
    dem = write_dem(tmp_path / "plane.tif")
    out = tmp_path / "bavaria.json"
    assert import_cli.run(parse(str(BAVARIA), str(out), "--dem", str(dem), "--network",
                                "off-road"), None) == 0
    line = capsys.readouterr().out
    assert line.count("\n") == 1 and "network 'off-road'" in line
    assert "0 edges without profile" in line
    road = read_map(BAVARIA, dem=dem, network="off-road")
    back = read_map(out)
    assert back.graph == road.graph and back.geographic and back.weight == "length"
    assert set(back.edge_data) == set(road.edge_data)
    for key, column in road.edge_data.items():
        if column.dtype == object:
            assert list(back.edge_data[key]) == list(column), key
        else:
            assert np.array_equal(back.edge_data[key], column, equal_nan=True), key
    assert np.array_equal(back.node_data["elevation"], road.node_data["elevation"])
    terrain = back.stats["terrain"]
    assert terrain["network"] == "off-road" and terrain["dem"] == str(dem)
    text = out.read_text()
    assert "None" not in text and '""' not in text and "NaN" not in text
    edges = json.loads(text)["edges"]
    service = next(item for item in edges if item["highway"] == "service")
    assert "tracktype" not in service and "width" not in service
    # Without a DEM: the tags alone, no profile facts.
    plain = tmp_path / "plain.json"
    import_cli.run(parse(str(BAVARIA), str(plain)), None)
    again = read_map(plain)
    assert set(again.edge_data) == {"highway", "tracktype", "surface", "smoothness", "width"}
    assert list(again.edge_data["tracktype"]) == list(read_map(BAVARIA).edge_data["tracktype"])


def test_bad_network_and_dem_are_input_errors(tmp_path):
    out = str(tmp_path / "o.json")
    with pytest.raises(InputError, match="unknown network; known: all, off-road"):
        import_cli.run(parse(str(BAVARIA), out, "--network", "roads"), None)
    with pytest.raises(InputError, match="file not found"):
        import_cli.run(parse(str(BAVARIA), out, "--dem", str(tmp_path / "absent.tif")), None)
    far = tmp_path / "far.tif"
    write_dem(far)
    with rasterio.open(far, "r+") as dataset:  # the same raster, moved 1 degree west
        t = dataset.transform
        dataset.transform = type(t)(t.a, t.b, t.c - 1.0, t.d, t.e, t.f)
    with pytest.raises(InputError, match="lies under none of the map's"):
        read_map(BAVARIA, dem=far)
    edge_list = tmp_path / "g.edgelist"
    edge_list.write_text("1 2 1.0\n")
    for argv in (("--dem", str(far)), ("--network", "off-road")):
        with pytest.raises(InputError, match="an option of OSM maps"):
            import_cli.run(parse(str(edge_list), out, *argv), None)
    with pytest.raises(InputError, match="an option of OSM maps"):
        read_map(example_map("fort-worth-dem.tif"), network="off-road")


def test_the_command_exits_2_with_one_line(tmp_path):
    done = subprocess.run([sys.executable, "-m", "maneuver.cli.main", "import", str(BAVARIA),
                           str(tmp_path / "o.json"), "--network", "roads"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1 and "network" in done.stderr
