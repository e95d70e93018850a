"""Elevation profiles of a road map's edges over an elevation model beside it.

``read_map("map.osm", dem="dem.tif")`` and ``maneuver import map.osm out.json --dem
dem.tif``: the thesis' planner reads two facts of an edge, its distance and its
maximum slope (§5.2.1); an OSM map gives the first, a DEM the second.  Each edge is
sampled along its way (the OSMnx ``geometry`` where segments were merged, else the
straight segment between its end nodes): every straight piece of the way at one point
per raster cell it crosses (as :mod:`.profiles` samples a terrain edge), heights read
bilinearly.  The edge then carries the facts a terrain graph's edges carry, under the
same keys and decimals (:data:`~.dem_map.EDGE_FACTS`): ``length`` (3-D metres),
``gain`` and ``loss`` (metres climbed and descended from tail to head), ``max_slope``
(degrees, the steepest sampled piece); each node its ``elevation``.  The weight stays
the map's own (OSM ``length``, 2-D metres): the terrain facts lie beside it.

An edge whose way meets a nodata cell or leaves the raster has no profile.  It is
kept (dropping it would change the road network under the user's feet, and a
mission that needs it would fail for a reason far from its cause) but with NaN
``length``, ``gain``, ``loss`` and ``max_slope``: nothing is made up.  Their number is
``stats["edges_without_profile"]`` and the import prints it.  A consumer that needs a
slope refuses a NaN in one line naming the edge (the multi-criteria terrain does);
NaN compares false, so a test ``slope <= limit`` leaves the edge out.  A DEM that
gives no edge a profile is refused: it does not lie under the map.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary.maps.mapgraph import MapGraph
from maneuver.problems.itinerary.terrain.dem_map import EDGE_FACTS, NODE_FACTS
from maneuver.problems.itinerary.terrain.elevation import (
    ElevationModel,
    geodesic_m,
    read_elevation,
)
from maneuver.problems.itinerary.terrain.profiles import segment_counts


def _pieces(polylines: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The straight pieces of every way: start and end lon/lat, and the edge of each."""
    starts = np.concatenate([line[:-1] for line in polylines])
    ends = np.concatenate([line[1:] for line in polylines])
    edge = np.repeat(np.arange(len(polylines)), [len(line) - 1 for line in polylines])
    return starts, ends, edge


def polyline_profiles(model: ElevationModel,
                      polylines: list[np.ndarray]) -> dict[str, np.ndarray]:
    """``length``, ``gain``, ``loss``, ``max_slope`` of each way (lon/lat vertices from
    tail to head), NaN where a sample falls in a hole or off the raster."""
    count = len(polylines)
    if not count:
        return {key: np.zeros(0) for key in EDGE_FACTS}
    starts, ends, edge = _pieces(polylines)
    rows_a, cols_a = model.xy_cell(*model.to_xy(starts[:, 0], starts[:, 1]))
    rows_b, cols_b = model.xy_cell(*model.to_xy(ends[:, 0], ends[:, 1]))
    ground = geodesic_m(starts[:, 0], starts[:, 1], ends[:, 0], ends[:, 1])
    splits = segment_counts(rows_a, cols_a, rows_b, cols_b)
    # One row of samples per piece, ``splits + 1`` points from start to end.
    piece = np.repeat(np.arange(len(splits)), splits + 1)
    offsets = np.concatenate([[0], np.cumsum(splits + 1)[:-1]])
    t = (np.arange(len(piece)) - offsets[piece]) / splits[piece]
    rows = rows_a[piece] + (rows_b - rows_a)[piece] * t
    cols = cols_a[piece] + (cols_b - cols_a)[piece] * t
    heights = model.sample_cells(rows, cols)
    holes = np.bincount(edge[piece], weights=np.isnan(heights), minlength=count) > 0
    inner = np.flatnonzero(t[:-1] < 1.0)  # a sample and the next one of its piece
    rise = heights[inner + 1] - heights[inner]
    step = ground[piece[inner]] / splits[piece[inner]]
    owner = edge[piece[inner]]
    rise = np.where(holes[owner], 0.0, rise)
    facts = {
        "length": np.bincount(owner, weights=np.hypot(step, rise), minlength=count),
        "gain": np.bincount(owner, weights=np.maximum(rise, 0.0), minlength=count),
        "loss": np.bincount(owner, weights=np.maximum(-rise, 0.0), minlength=count),
    }
    steepest = np.zeros(count)
    np.maximum.at(steepest, owner, np.degrees(np.arctan2(np.abs(rise), step)))
    facts["max_slope"] = steepest
    return {key: np.where(holes, np.nan, value) for key, value in facts.items()}


def add_profiles(road: MapGraph, polylines: list[np.ndarray], dem: Any) -> MapGraph:
    """``road`` with the profile of each canonical edge's way (``polylines``) over the
    elevation model ``dem`` beside its tags, and the DEM's facts in ``stats``."""
    source = str(dem)
    if not isinstance(dem, str | Path) or not str(dem):
        raise InputError("expected the path of an elevation model (.tif)", field="dem",
                         value=dem)
    model = read_elevation(Path(dem))
    facts = polyline_profiles(model, polylines)
    missing = int(np.isnan(facts["max_slope"]).sum())
    if polylines and missing == len(polylines):
        raise InputError(f"the elevation model lies under none of the map's "
                         f"{len(polylines)} edges (every way meets nodata or leaves the "
                         f"raster)", source=source, field="dem")
    positions = road.graph.positions
    assert positions is not None  # a geographic map, checked by the caller
    elevation = model.sample_lonlat(positions[:, 0], positions[:, 1])
    road.edge_data.update({key: np.round(value, EDGE_FACTS[key])
                           for key, value in facts.items()})
    road.node_data["elevation"] = np.round(elevation, NODE_FACTS["elevation"])
    road.stats.update({"dem": source, "dem_crs": model.crs,
                       "dem_cell_size_m": round(model.cell_size_m(), 3),
                       "edges_without_profile": missing,
                       "nodes_without_elevation": int(np.isnan(elevation).sum())})
    return road
