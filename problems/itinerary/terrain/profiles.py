"""Elevation profiles of straight edges over an elevation model.

An edge between two points of the raster is sampled every half cell along its
longer axis (``2k`` segments for an edge ``k`` cells long), heights read bilinearly
(:meth:`~.elevation.ElevationModel.sample_cells`).  Half a cell, because a bilinear
sample is missing wherever one of its four cells is a hole: a segment through any
part of a hole cell stays about a cell within that missing zone, so a sample every
half cell cannot step over it (one per cell could, at a corner).  From the profile
come the facts the thesis' planner reads of an edge (§5.2.1: its distance and its
maximum slope) and those a vehicle model needs:

- ``length_2d``: the geodesic ground length, metres; ``length``: the 3-D length;
- ``gain`` / ``loss``: metres climbed / descended from tail to head;
- ``max_slope``: the steepest segment, degrees (``grade`` is the same in percent);
- ``time`` and ``energy`` (:mod:`.costs`).

An edge any of whose samples falls in a hole (nodata) or off the raster has no
profile: it is left out of the graph, so no path ever crosses a hole.
"""

from __future__ import annotations

import numpy as np

from maneuver.problems.itinerary.terrain.costs import Vehicle, segment_costs
from maneuver.problems.itinerary.terrain.elevation import ElevationModel, geodesic_m

PROFILE_KEYS = ("length_2d", "length", "gain", "loss", "max_slope", "grade", "time",
                "energy", "energy_reverse")


def segment_counts(rows_a: np.ndarray, cols_a: np.ndarray, rows_b: np.ndarray,
                   cols_b: np.ndarray) -> np.ndarray:
    """Segments per edge: two per cell it spans along its longer axis (>= 2)."""
    span = np.maximum(np.abs(rows_b - rows_a), np.abs(cols_b - cols_a))
    return np.maximum(2, np.ceil(2 * span - 1e-9)).astype(np.int64)


def edge_profiles(model: ElevationModel, rows_a: np.ndarray, cols_a: np.ndarray,
                  rows_b: np.ndarray, cols_b: np.ndarray, vehicle: Vehicle,
                  ground: np.ndarray | None = None) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The profile facts of edges from fractional cells ``a`` to ``b``, and the mask of
    edges that have a profile (no sample in a hole).  ``ground``: the edges' ground
    lengths when the caller knows them (else geodesic between the cell centres)."""
    rows_a, cols_a, rows_b, cols_b = (np.asarray(v, dtype=np.float64)
                                      for v in (rows_a, cols_a, rows_b, cols_b))
    count = len(rows_a)
    if ground is None:
        x_a, y_a = model.cell_xy(rows_a, cols_a)
        x_b, y_b = model.cell_xy(rows_b, cols_b)
        lon_a, lat_a = model.lonlat(x_a, y_a)
        lon_b, lat_b = model.lonlat(x_b, y_b)
        ground = geodesic_m(lon_a, lat_a, lon_b, lat_b)
    facts = {key: np.zeros(count) for key in PROFILE_KEYS}
    valid = np.zeros(count, dtype=bool)
    segments = segment_counts(rows_a, cols_a, rows_b, cols_b)
    for k in np.unique(segments).tolist():
        group = np.flatnonzero(segments == k)
        t = np.linspace(0.0, 1.0, k + 1)
        rows = rows_a[group, None] + (rows_b - rows_a)[group, None] * t
        cols = cols_a[group, None] + (cols_b - cols_a)[group, None] * t
        group_facts, ok = profile_facts(model.sample_cells(rows, cols), ground[group],
                                        vehicle)
        valid[group] = ok
        for key, value in group_facts.items():
            facts[key][group] = value
    return facts, valid


def profile_facts(heights: np.ndarray, ground: np.ndarray,
                  vehicle: Vehicle) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The facts of edges whose ``k + 1`` evenly spaced samples are the rows of
    ``heights`` (``edges x (k + 1)``, NaN: a hole) over ``ground`` metres, and the mask of
    edges without a hole (their facts are 0 elsewhere)."""
    ok = ~np.isnan(heights).any(axis=1)
    rise = np.diff(np.where(ok[:, None], heights, 0.0), axis=1)
    step = (ground / rise.shape[1])[:, None]
    costs = segment_costs(step, rise, vehicle)
    steepest = np.abs(rise).max(axis=1) / np.maximum(step[:, 0], 1e-12)
    facts = {"length_2d": np.where(ok, ground, 0.0),
             "gain": np.maximum(rise, 0.0).sum(axis=1),
             "loss": np.maximum(-rise, 0.0).sum(axis=1),
             "max_slope": np.degrees(np.arctan(steepest)), "grade": 100.0 * steepest}
    for key in ("length", "time", "energy", "energy_reverse"):
        facts[key] = np.where(ok, costs[key], 0.0)
    return facts, ok
