"""Graphs over an elevation model: a lattice of its cells or a sampled Delaunay graph.

Thesis §5.1 builds its terrains as graphs over a 3D map; these are the two usual
ways of doing so on a raster:

- :func:`lattice_edges`: one node per cell (every ``step``-th row and column, to
  coarsen), 8-neighbour edges (orthogonal and diagonal);
- :func:`sampled_edges`: ``nodes`` points drawn uniformly over the raster's land
  (seeded), joined by the edges of their Delaunay triangulation.

Cells without data are holes: no node sits in one and no edge crosses one
(:mod:`.profiles`).  Both return a :class:`TerrainEdges`, which :mod:`.dem_map`
turns into a graph with the chosen cost.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary.terrain.costs import Vehicle
from maneuver.problems.itinerary.terrain.elevation import ElevationModel, geodesic_m
from maneuver.problems.itinerary.terrain.profiles import (
    PROFILE_KEYS,
    edge_profiles,
    profile_facts,
)
from maneuver.progress import Progress

#: Lattice neighbours of a node as (row, col) offsets, each edge found once from its
#: lower-index end: east, south, south-east, south-west.
NEIGHBOUR_OFFSETS = ((0, 1), (1, 0), (1, 1), (1, -1))
#: Points drawn per round when sampling land, as a multiple of those still needed.
OVERSAMPLING = 1.5
MAX_SAMPLING_ROUNDS = 50


@dataclass(frozen=True, eq=False)
class TerrainEdges:
    """Nodes (ids, lon/lat, elevation, raster cell) and undirected edges
    ``tails[k] < heads[k]`` (node indices) with their profile facts; ``dropped``
    counts the candidate edges left out and why."""

    node_ids: list[int]
    lonlat: np.ndarray
    elevation: np.ndarray
    tails: np.ndarray
    heads: np.ndarray
    facts: dict[str, np.ndarray]
    dropped: dict[str, int]
    layout: dict[str, object]


def _lattice_nodes(model: ElevationModel, step: int) -> tuple[np.ndarray, np.ndarray]:
    """Lattice rows/cols (raster cells) and the ``lattice -> node index`` grid (-1:
    a hole)."""
    rows = np.arange(0, model.shape[0], step)
    cols = np.arange(0, model.shape[1], step)
    land = ~np.isnan(model.heights[np.ix_(rows, cols)])
    grid = np.full(land.shape, -1, dtype=np.int64)
    grid[land] = np.arange(int(land.sum()))
    return grid, np.argwhere(land)


def _cell_ids(model: ElevationModel, rows: np.ndarray, cols: np.ndarray) -> list[int]:
    """Lattice node ids: each cell's row-major number in the full raster."""
    full_cols = model.full_shape[1] or model.shape[1]
    return ((rows + model.row_offset) * full_cols + cols + model.col_offset).tolist()


def _nodes(model: ElevationModel, rows: np.ndarray,
           cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lon/lat and elevation of fractional cell positions."""
    x, y = model.cell_xy(rows, cols)
    lon, lat = model.lonlat(x, y)
    return np.column_stack([lon, lat]), model.sample_cells(rows, cols)


def lattice_edges(model: ElevationModel, step: int = 1, vehicle: Vehicle | None = None,
                  show_progress: bool = False) -> TerrainEdges:
    """The 8-neighbour lattice over every ``step``-th cell (module docstring)."""
    if isinstance(step, bool) or not isinstance(step, int) or step < 1:
        raise InputError("expected an integer >= 1", source=model.source, field="step",
                         value=step)
    vehicle = vehicle or Vehicle()
    grid, cells = _lattice_nodes(model, step)
    if len(cells) < 2:
        raise InputError("fewer than 2 cells with data at this step", source=model.source,
                         field="step", value=step)
    lattice_rows, lattice_cols = cells[:, 0], cells[:, 1]
    ids = _cell_ids(model, lattice_rows * step, lattice_cols * step)
    lonlat, elevation = _nodes(model, lattice_rows * step, lattice_cols * step)
    tails_all, heads_all, facts_all = [], [], []
    holes = 0
    with Progress(len(NEIGHBOUR_OFFSETS), "lattice edges", enabled=show_progress) as bar:
        for dr, dc in NEIGHBOUR_OFFSETS:
            r2, c2 = lattice_rows + dr, lattice_cols + dc
            inside = (r2 < grid.shape[0]) & (c2 >= 0) & (c2 < grid.shape[1])
            tails = np.flatnonzero(inside)
            heads = grid[r2[inside], c2[inside]]
            land = heads >= 0
            tails, heads = tails[land], heads[land]
            ground = _ground(model, lonlat, lattice_rows, tails, heads, step)
            heights = _lattice_samples(model.heights, lattice_rows[tails] * step,
                                       lattice_cols[tails] * step, dr, dc, step)
            facts, ok = profile_facts(heights, ground, vehicle)
            holes += int((~ok).sum())
            tails_all.append(tails[ok])
            heads_all.append(heads[ok])
            facts_all.append({key: value[ok] for key, value in facts.items()})
            bar.advance(1)
    layout = {"kind": "lattice", "step": step, "cells": int(model.heights.size),
              "nodata_cells": int(np.isnan(model.heights).sum())}
    return TerrainEdges(ids, lonlat, elevation, np.concatenate(tails_all),
                        np.concatenate(heads_all),
                        {key: np.concatenate([f[key] for f in facts_all])
                         for key in PROFILE_KEYS},
                        {"edges_over_holes": holes}, layout)


def _lattice_samples(heights: np.ndarray, rows: np.ndarray, cols: np.ndarray, dr: int,
                     dc: int, step: int) -> np.ndarray:
    """The half-cell samples of lattice edges from cells ``(rows, cols)`` by ``(dr, dc)``
    lattice steps: exactly :meth:`~.elevation.ElevationModel.sample_cells` at those
    points (a half-cell point is the mean of its two or four cells, NaN when one is a
    hole), by indexing instead of interpolating: a million-cell raster in a second."""
    samples = np.empty((len(rows), 2 * step + 1))
    for j in range(2 * step + 1):
        half_rows, half_cols = 2 * rows + dr * j, 2 * cols + dc * j
        r0, c0 = half_rows // 2, half_cols // 2
        r1, c1 = r0 + half_rows % 2, c0 + half_cols % 2
        samples[:, j] = (heights[r0, c0] + heights[r1, c0] + heights[r0, c1]
                         + heights[r1, c1]) / 4.0
    return samples


def _ground(model: ElevationModel, lonlat: np.ndarray, lattice_rows: np.ndarray,
            tails: np.ndarray, heads: np.ndarray, step: int) -> np.ndarray:
    """Geodesic ground lengths of lattice edges; on a north-up lon/lat raster an edge's
    length depends only on its row and direction, so one geodesic per row serves."""
    rotation = model.transform[1], model.transform[3]
    if not model.geographic or rotation != (0.0, 0.0):
        return geodesic_m(lonlat[tails, 0], lonlat[tails, 1], lonlat[heads, 0],
                          lonlat[heads, 1])
    rows = lattice_rows[tails]
    first = np.unique(rows, return_index=True)
    pick = tails[first[1]], heads[first[1]]
    per_row = geodesic_m(lonlat[pick[0], 0], lonlat[pick[0], 1], lonlat[pick[1], 0],
                         lonlat[pick[1], 1])
    return per_row[np.searchsorted(first[0], rows)]


def _land_points(model: ElevationModel, count: int,
                 rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``count`` fractional cells drawn uniformly over the cells with data."""
    rows_max, cols_max = model.shape[0] - 1, model.shape[1] - 1
    rows: list[np.ndarray] = []
    cols: list[np.ndarray] = []
    found = 0
    for _ in range(MAX_SAMPLING_ROUNDS):
        draw = int((count - found) * OVERSAMPLING) + 8
        r = rng.uniform(0, rows_max, draw)
        c = rng.uniform(0, cols_max, draw)
        land = ~np.isnan(model.sample_cells(r, c))
        rows.append(r[land])
        cols.append(c[land])
        found += int(land.sum())
        if found >= count:
            break
    if found < count:
        raise InputError(f"found only {found} points with data after "
                         f"{MAX_SAMPLING_ROUNDS} rounds of sampling", source=model.source,
                         field="nodes", value=count)
    return np.concatenate(rows)[:count], np.concatenate(cols)[:count]


def sampled_edges(model: ElevationModel, nodes: int, seed: int = 0,
                  vehicle: Vehicle | None = None) -> TerrainEdges:
    """``nodes`` seeded points over the land and their Delaunay edges."""
    if isinstance(nodes, bool) or not isinstance(nodes, int) or nodes < 3:
        raise InputError("expected an integer >= 3", source=model.source, field="nodes",
                         value=nodes)
    from scipy.spatial import Delaunay  # scipy.spatial costs start-up; only here

    vehicle = vehicle or Vehicle()
    rows, cols = _land_points(model, nodes, np.random.default_rng([int(seed), 24]))
    lonlat, elevation = _nodes(model, rows, cols)
    ids = list(range(nodes))
    planar = np.column_stack([lonlat[:, 0] * np.cos(np.radians(lonlat[:, 1].mean())),
                              lonlat[:, 1]])
    triangles = Delaunay(planar).simplices
    pairs = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [0, 2]]])
    pairs = np.unique(np.sort(pairs, axis=1), axis=0)
    tails, heads = pairs[:, 0], pairs[:, 1]
    facts, ok = edge_profiles(model, rows[tails], cols[tails], rows[heads], cols[heads],
                              vehicle)
    layout = {"kind": "sampled", "nodes": nodes, "seed": seed,
              "cells": int(model.heights.size),
              "nodata_cells": int(np.isnan(model.heights).sum())}
    return TerrainEdges(ids, lonlat, elevation, tails[ok], heads[ok],
                        {key: value[ok] for key, value in facts.items()},
                        {"edges_over_holes": int((~ok).sum())}, layout)
