"""Elevation models as terrain graphs, on the shipped HydroSHEDS DEM (Fort Worth) and on
synthetic rasters whose slopes are known by hand."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from maneuver.errors import InputError
from maneuver.problems.itinerary.maps import example_map, read_map
from maneuver.problems.itinerary.terrain import Vehicle, read_elevation
from maneuver.problems.itinerary.terrain.costs import GRAVITY

rasterio = pytest.importorskip("rasterio")
DEM = example_map("fort-worth-dem.tif")
#: A window of the DEM: 25 x 25 cells near its north-west corner.
WINDOW = [-97.485, 32.80, -97.464, 32.8217]
EARTH_RADIUS = 6_371_008.8


def haversine(lon1: float, lat1: float, lon2: float, lat2: float) -> float:
    """Great-circle metres on a sphere (an independent check of the geodesic lengths:
    it differs from the WGS84 ellipsoid by well under 0.5 %)."""
    p1, p2 = math.radians(lat1), math.radians(lat2)
    dp, dl = p2 - p1, math.radians(lon2 - lon1)
    a = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2 * EARTH_RADIUS * math.asin(math.sqrt(a))


def write_raster(path, heights, transform, crs="EPSG:4326", nodata=-9999.0):
    """A one-band float GeoTIFF."""
    heights = np.asarray(heights, dtype=np.float32)
    with rasterio.open(path, "w", driver="GTiff", height=heights.shape[0],
                       width=heights.shape[1], count=1, dtype="float32", crs=crs,
                       transform=transform, nodata=nodata) as out:
        out.write(heights, 1)
    return path


def test_elevations_read_back_at_known_cells():
    """The first cells of the file (int16 metres, read by gdalinfo-equivalent rasterio)."""
    model = read_elevation(DEM)
    assert model.shape == (359, 367) and model.geographic
    assert model.heights[0, :5].tolist() == [214, 212, 210, 209, 208]
    assert model.heights[2, :5].tolist() == [211, 209, 204, 202, 202]
    assert np.nanmin(model.heights) == 147 and np.nanmax(model.heights) == 298
    mapped = read_map(DEM, bbox=WINDOW)
    ids = mapped.graph.index
    elevation = mapped.node_data["elevation"]
    assert elevation[ids[0]] == 214 and elevation[ids[367 * 2 + 3]] == 202


def test_slopes_against_a_hand_computation():
    """Edge (0,0)-(0,1): heights 214 -> 212 over one cell east, sampled every half cell
    (213 halfway: two halves dropping 1 m); (0,0)-(1,1): 214 -> 210 over a diagonal, the
    midpoint the mean of the four cells (214, 212, 214, 210): drops of 1.5 m and
    2.5 m."""
    mapped = read_map(DEM, bbox=WINDOW)
    graph = mapped.graph
    model = read_elevation(DEM)
    a, b = model.transform[0], model.transform[4]
    lon0, lat0 = model.transform[2] + a / 2, model.transform[5] + b / 2
    assert model.heights[1, :2].tolist() == [214, 210]
    cases = {(0, 1): (lon0 + a, lat0, (1.0, 1.0)),
             (0, 368): (lon0 + a, lat0 + b, (1.5, 2.5))}
    keys = {(int(t), int(h)): k for k, (t, h) in enumerate(
        zip(graph.edge_tails, graph.edge_heads, strict=True))}
    for (u, v), (lon1, lat1, drops) in cases.items():
        k = keys[(graph.index[u], graph.index[v])]
        half = haversine(lon0, lat0, lon1, lat1) / 2
        assert mapped.edge_data["max_slope"][k] == pytest.approx(
            math.degrees(math.atan(max(drops) / half)), rel=5e-3)
        assert mapped.edge_data["length"][k] == pytest.approx(
            sum(math.hypot(half, drop) for drop in drops), rel=5e-3)
        assert graph.edge_weights[k] == mapped.edge_data["length"][k]
        assert mapped.edge_data["gain"][k] == 0
        assert mapped.edge_data["loss"][k] == sum(drops)


def test_a_plane_has_its_slope_everywhere(tmp_path):
    """A projected (UTM) plane rising 5 m per 100 m cell eastward: east-west edges have
    atan(0.05), diagonals atan(0.05 / sqrt 2), north-south edges 0."""
    cols = np.arange(12)
    heights = np.tile(100.0 + 5.0 * cols, (10, 1))
    transform = rasterio.transform.from_origin(500_000, 3_600_000, 100, 100)
    path = write_raster(tmp_path / "plane.tif", heights, transform, crs="EPSG:32614")
    mapped = read_map(path)
    graph, data = mapped.graph, mapped.edge_data
    assert mapped.geographic and np.all(np.abs(graph.positions[:, 1] - 32.5) < 0.1)
    ids = np.array(graph.node_ids)
    dcol = np.abs(ids[graph.edge_heads] % 12 - ids[graph.edge_tails] % 12)
    drow = np.abs(ids[graph.edge_heads] // 12 - ids[graph.edge_tails] // 12)
    east = (dcol == 1) & (drow == 0)
    north = (dcol == 0) & (drow == 1)
    diagonal = (dcol == 1) & (drow == 1)
    assert east.sum() == 10 * 11 and north.sum() == 9 * 12 and diagonal.sum() == 2 * 9 * 11
    # UTM's scale factor near the central meridian is 0.9996: ground cells are 100.04 m
    assert np.allclose(data["max_slope"][east], math.degrees(math.atan(0.05)), rtol=2e-3)
    assert np.allclose(data["max_slope"][diagonal],
                       math.degrees(math.atan(5 / (100 * math.sqrt(2)))), rtol=2e-3)
    assert np.all(data["max_slope"][north] == 0)
    assert np.allclose(data["gain"][east] + data["loss"][east], 5.0)


def test_nodata_cells_are_holes_never_in_a_path(tmp_path):
    """A block of nodata in the middle of the DEM: no node in it, no edge across it, and a
    mission from one side to the other walks around it (lattice and sampled graph)."""
    model = read_elevation(DEM, bbox=[-97.485, 32.76, -97.40, 32.8217])
    heights = model.heights.copy()
    rows, cols = heights.shape
    hole = (slice(rows // 4, 3 * rows // 4), slice(cols // 2 - 3, cols // 2 + 3))
    heights[hole] = -9999.0
    a, b, c, d, e, f = model.transform
    path = write_raster(tmp_path / "holed.tif", heights, rasterio.Affine(a, b, c, d, e, f))
    holed = read_elevation(path)
    assert np.isnan(holed.heights).sum() == heights[hole].size
    west, east = [-97.47, 32.79], [-97.42, 32.79]
    for options in ({"step": 1}, {"nodes": 400, "seed": 3}):
        mapped = read_map(path, **options)
        assert mapped.stats["nodata_cells"] == heights[hole].size
        from maneuver.problems.itinerary.maps.missions import mission_on_map
        from maneuver.stack import load_stack

        mission = mission_on_map(mapped, {"start": west, "dest": east, "mandatory": []})
        result = load_stack("itinerary").solve(mission)
        walk = result.solution["path"]
        lonlat = mapped.graph.positions[[mapped.graph.index[v] for v in walk]]
        for (lon1, lat1), (lon2, lat2) in itertools.pairwise(lonlat):
            t = np.linspace(0, 1, 50)
            samples = holed.sample_lonlat(lon1 + (lon2 - lon1) * t, lat1 + (lat2 - lat1) * t)
            assert not np.isnan(samples).any(), "a walk crosses the nodata block"
        if "nodes" in options:
            assert mapped.stats["edges_over_holes"] > 0


def test_max_slope_leaves_out_steep_edges():
    full = read_map(DEM, bbox=WINDOW)
    limited = read_map(DEM, bbox=WINDOW, max_slope=2.0)
    steep = int((full.edge_data["max_slope"] > 2.0).sum())
    assert steep > 0 and limited.stats["edges_too_steep"] == steep
    assert limited.graph.m == full.graph.m - steep
    assert limited.edge_data["max_slope"].max() <= 2.0


def test_cost_models_time_and_energy():
    """Time is length over a speed that falls with the slope; energy is directed and the
    two arcs of an edge differ by exactly m g (h_head - h_tail)."""
    vehicle = Vehicle(speed=8.0, mass=2000.0)
    length = read_map(DEM, bbox=WINDOW)
    time = read_map(DEM, bbox=WINDOW, weight="time", vehicle=vehicle)
    energy = read_map(DEM, bbox=WINDOW, weight="energy", vehicle=vehicle)
    assert not time.graph.directed and energy.graph.directed
    assert energy.graph.m == 2 * length.graph.m
    assert np.all(time.graph.edge_weights >= length.graph.edge_weights / 8.0 - 1e-3)
    flat = length.edge_data["max_slope"] == 0
    assert np.allclose(time.graph.edge_weights[flat], length.graph.edge_weights[flat] / 8.0,
                       atol=1e-3)
    graph = energy.graph
    elevation = energy.node_data["elevation"]
    arcs = {(int(t), int(h)): w for t, h, w in zip(graph.edge_tails, graph.edge_heads,
                                                    graph.edge_weights, strict=True)}
    checked = 0
    for (t, h), forward in list(arcs.items())[:300]:
        backward = arcs[(h, t)]
        rise = elevation[h] - elevation[t]
        assert forward - backward == pytest.approx(2000 * GRAVITY * rise / 1000, abs=2e-3)
        checked += 1
    assert checked == 300


def test_window_keeps_the_full_raster_cell_ids():
    window = read_map(DEM, bbox=WINDOW)
    model = read_elevation(DEM)
    for node in list(window.graph.node_ids)[::97]:
        row, col = divmod(node, 367)
        k = window.graph.index[node]
        assert window.node_data["elevation"][k] == model.heights[row, col]


@pytest.mark.parametrize(("options", "field"), [
    ({"step": 0}, "step"), ({"nodes": 2}, "nodes"), ({"max_slope": 91}, "max_slope"),
    ({"bbox": [0, 0, 1, 1]}, "bbox"), ({"bbox": [1, 2, 3]}, "bbox"),
    ({"weight": "speed"}, "cost"), ({"weight": "energy", "directed": False}, "directed"),
])
def test_bad_options_name_their_field(options, field):
    with pytest.raises(InputError) as info:
        read_map(DEM, **options)
    assert info.value.field == field and str(DEM) in str(info.value)


def test_terrain_options_are_refused_on_a_road_map():
    with pytest.raises(InputError, match="elevation model"):
        read_map(example_map("west-oakland.graphml"), step=2)


def test_a_file_that_is_no_raster_is_one_clear_error(tmp_path):
    bad = tmp_path / "bad.tif"
    bad.write_text("not a GeoTIFF")
    with pytest.raises(InputError, match="cannot read the elevation model"):
        read_map(bad)


@pytest.mark.parametrize("step", [1, 3])
def test_lattice_samples_by_indexing_equal_the_bilinear_samples(tmp_path, step):
    """The lattice reads its half-cell samples by indexing; they must be the bilinear
    samples of ``ElevationModel.sample_cells`` at the same points, holes included."""
    from maneuver.problems.itinerary.terrain.graphs import NEIGHBOUR_OFFSETS, _lattice_samples

    model = read_elevation(DEM, bbox=WINDOW)
    heights = model.heights.copy()
    heights[5:8, 6:9] = np.nan  # a hole: NaN samples must agree too
    holed = type(model)(heights, model.transform, model.crs, model.geographic, model.source)
    rows_count, cols_count = heights.shape
    rng = np.random.default_rng(step)
    holes_met = 0
    for dr, dc in NEIGHBOUR_OFFSETS:
        rows = rng.integers(0, (rows_count - 1) // step - dr, 200) * step
        cols = (rng.integers(1, (cols_count - 1) // step - 1, 200)) * step
        fast = _lattice_samples(holed.heights, rows, cols, dr, dc, step)
        t = np.linspace(0.0, 1.0, 2 * step + 1)
        slow = holed.sample_cells(rows[:, None] + dr * step * t, cols[:, None] + dc * step * t)
        assert np.array_equal(np.isnan(fast), np.isnan(slow))
        holes_met += int(np.isnan(fast).any(axis=1).sum())
        assert np.allclose(np.nan_to_num(fast), np.nan_to_num(slow), rtol=0, atol=1e-9)
    assert holes_met > 0  # the hole was sampled
