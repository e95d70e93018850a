"""Shaded relief of a terrain map: what the picture (``maneuver plot``) and the operator
page (``maneuver serve``) draw under the graph (docs/pictures.md, docs/service.md).

The thesis' planner reads an edge's distance and its maximum slope (§5.2.1); an
operator checking a walk wants to see the hills those slopes come from.  A hillshade
shows them without a colour scale to read: each cell is lit from the north-west
(azimuth 315°, altitude 45°, the cartographic convention, so that hills look raised
rather than sunken) and its brightness is the cosine between the sun and the ground's
normal.  The gradients are Horn's (the 3 x 3 weighted differences ESRI, GDAL and QGIS
use), in metres per metre: a degree cell is converted to metres at its own latitude,
or a hill near the pole would look ten times too steep east-west.

Two sources give the heights: the elevation model itself (:func:`model_relief`, a
``.tif`` map or ``--dem FILE``), or, for a graph file that kept only its nodes'
elevations (``maneuver import DEM.tif t.json``), a linear interpolation of those
onto a grid (:func:`scattered_relief`; NaN outside the nodes' convex hull, where
nothing is known).  Either way the result is a :class:`Relief` on a regular
longitude/latitude grid, north row first, so that it lies under the node positions
as they are drawn.  :func:`relief_png` encodes one as a grey PNG with transparent holes
(zlib only: the service draws it without matplotlib).

numpy and scipy only; scipy is imported by :func:`scattered_relief` alone.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from maneuver.problems.itinerary.terrain.elevation import ElevationModel

#: The sun of a standard hillshade: from the north-west, 45° above the horizon.
AZIMUTH = 315.0
ALTITUDE = 45.0
#: The longest side of a relief grid, cells: finer than a picture's pixels shows nothing
#: more, and a 10^4 x 10^4 DEM would take seconds to shade.
MAX_CELLS = 800
#: The most nodes a relief from node heights triangulates: a lattice of 131k cells
#: would take Qhull seconds for a picture whose grid has at most MAX_CELLS / 2 cells a
#: side; a fixed seeded sample keeps the picture reproducible.
MAX_RELIEF_NODES = 20_000
#: The least span of shades a picture stretches to its grey range (:func:`display_range`).
MIN_CONTRAST = 0.15


@dataclass(frozen=True, eq=False)
class Relief:
    """A hillshade on a regular grid: ``shade`` (rows x cols, 0 = dark, 1 = lit, NaN =
    no data) and the ``heights`` it was shaded from (metres), the centres of the
    columns (``x``, west to east) and of the rows (``y``, north to south), in the map's
    coordinates (longitude/latitude on a geographic map); ``source`` says where the
    heights came from (``"elevation model"`` or ``"node elevations"``)."""

    shade: np.ndarray
    heights: np.ndarray
    x: np.ndarray
    y: np.ndarray
    source: str

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(west, south, east, north)`` of the grid's outer cell edges."""
        half_x = abs(float(self.x[1] - self.x[0])) / 2 if self.x.size > 1 else 0.0
        half_y = abs(float(self.y[0] - self.y[1])) / 2 if self.y.size > 1 else 0.0
        return (float(self.x[0]) - half_x, float(self.y[-1]) - half_y,
                float(self.x[-1]) + half_x, float(self.y[0]) + half_y)


def metres_per_degree(latitude: Any) -> tuple[np.ndarray, np.ndarray]:
    """Metres per degree of longitude and of latitude on the WGS84 ellipsoid at
    ``latitude`` (degrees; the series of the US National Geospatial-Intelligence Agency,
    exact to a centimetre)."""
    phi = np.radians(np.asarray(latitude, dtype=np.float64))
    per_lon = 111412.84 * np.cos(phi) - 93.5 * np.cos(3 * phi) + 0.118 * np.cos(5 * phi)
    per_lat = 111132.92 - 559.82 * np.cos(2 * phi) + 1.175 * np.cos(4 * phi) \
        - 0.0023 * np.cos(6 * phi)
    return per_lon, per_lat


def hillshade(heights: np.ndarray, dx: Any, dy: Any, azimuth: float = AZIMUTH,
              altitude: float = ALTITUDE) -> np.ndarray:
    """Horn's hillshade of ``heights`` (rows x cols, row 0 north), in ``[0, 1]``.

    ``dx`` / ``dy``: the cell's east-west and north-south size in metres, a number or
    one per row (degree cells shrink east-west towards the poles).  With the 3 x 3
    window ``a b c / d e f / g h i`` around a cell, ``dz/dx = ((c + 2f + i) - (a + 2d +
    g)) / 8dx`` and ``dz/dy = ((g + 2h + i) - (a + 2b + c)) / 8dy``; the slope is
    ``atan(hypot(dz/dx, dz/dy))``, the aspect ``atan2(dz/dy, -dz/dx)`` and the shade
    ``cos(zenith) cos(slope) + sin(zenith) sin(slope) cos(azimuth - aspect)`` with the
    sun's azimuth in the same mathematical angle (``90 - azimuth``), clipped at 0
    (ground turned away from the sun).  Border cells repeat their edge; a hole (NaN)
    darkens nothing but its neighbours, which become NaN too.
    """
    z = np.pad(np.asarray(heights, dtype=np.float64), 1, mode="edge")
    rows, cols = z.shape[0] - 2, z.shape[1] - 2
    dx = np.broadcast_to(np.asarray(dx, dtype=np.float64).reshape(-1, 1), (rows, 1))
    dy = np.broadcast_to(np.asarray(dy, dtype=np.float64).reshape(-1, 1), (rows, 1))

    def window(r: int, c: int) -> np.ndarray:
        return z[r:r + rows, c:c + cols]

    dz_dx = ((window(0, 2) + 2 * window(1, 2) + window(2, 2))
             - (window(0, 0) + 2 * window(1, 0) + window(2, 0))) / (8 * dx)
    dz_dy = ((window(2, 0) + 2 * window(2, 1) + window(2, 2))
             - (window(0, 0) + 2 * window(0, 1) + window(0, 2))) / (8 * dy)
    slope = np.arctan(np.hypot(dz_dx, dz_dy))
    aspect = np.arctan2(dz_dy, -dz_dx)
    zenith = math.radians(90.0 - altitude)
    sun = math.radians((360.0 - azimuth + 90.0) % 360.0)
    shade = (math.cos(zenith) * np.cos(slope)
             + math.sin(zenith) * np.sin(slope) * np.cos(sun - aspect))
    return np.clip(shade, 0.0, 1.0)


def _stride(shape: tuple[int, int], max_cells: int) -> int:
    return max(1, math.ceil(max(shape) / max_cells))


def model_relief(model: ElevationModel, max_cells: int = MAX_CELLS) -> Relief:
    """The hillshade of an elevation model, on a longitude/latitude grid.

    A raster longer than ``max_cells`` on a side is read every ``k``-th cell (the
    shade of a 100 m hill survives; a picture has fewer pixels anyway).  A geographic
    raster is its own grid; a projected one (a UTM LiDAR tile) is shaded in its own
    metres, then each cell of a longitude/latitude grid over it takes the shade of the
    raster cell it falls in, so that the relief lies under the graph's lon/lat nodes.
    """
    k = _stride(model.shape, max_cells)
    heights = model.heights[::k, ::k]
    rows = np.arange(heights.shape[0]) * k
    cols = np.arange(heights.shape[1]) * k
    a, b, _, d, e, _ = model.transform
    if model.geographic:
        x, _ = model.cell_xy(np.zeros(cols.size), cols)
        _, y = model.cell_xy(rows, np.zeros(rows.size))
        per_lon, per_lat = metres_per_degree(y)
        shade = hillshade(heights, abs(a) * k * per_lon, abs(e) * k * per_lat)
        if e > 0:  # a south-up raster: north row first, as every Relief is
            heights, shade, y = heights[::-1], shade[::-1], y[::-1]
        if a < 0:
            heights, shade, x = heights[:, ::-1], shade[:, ::-1], x[::-1]
        return Relief(shade, heights, x, y, "elevation model")
    shade = hillshade(heights if e < 0 else heights[::-1],
                      math.hypot(a, d) * k, math.hypot(b, e) * k)
    shade = shade if e < 0 else shade[::-1]
    return _resampled(model, heights, shade, k)


def _resampled(model: ElevationModel, heights: np.ndarray, shade: np.ndarray,
               k: int) -> Relief:
    """A projected raster's shade and heights on a lon/lat grid over it (nearest
    cell)."""
    n_rows, n_cols = model.shape
    edge_r = np.array([0, 0, n_rows - 1, n_rows - 1, n_rows // 2, 0, n_rows - 1, n_rows // 2],
                      dtype=np.float64)
    edge_c = np.array([0, n_cols - 1, 0, n_cols - 1, 0, n_cols // 2, n_cols // 2,
                       n_cols - 1], dtype=np.float64)
    lon, lat = model.lonlat(*model.cell_xy(edge_r, edge_c))
    x = np.linspace(lon.min(), lon.max(), shade.shape[1])
    y = np.linspace(lat.max(), lat.min(), shade.shape[0])
    grid_lon, grid_lat = np.meshgrid(x, y)
    row, col = model.xy_cell(*model.to_xy(grid_lon.ravel(), grid_lat.ravel()))
    row, col = np.round(row / k), np.round(col / k)
    inside = (row >= 0) & (col >= 0) & (row < shade.shape[0]) & (col < shade.shape[1])
    r = np.where(inside, row, 0).astype(np.int64)
    c = np.where(inside, col, 0).astype(np.int64)
    out_shade = np.where(inside, shade[r, c], np.nan).reshape(grid_lon.shape)
    out_heights = np.where(inside, heights[r, c], np.nan).reshape(grid_lon.shape)
    return Relief(out_shade, out_heights, x, y, "elevation model")


def scattered_relief(positions: np.ndarray, elevations: np.ndarray, geographic: bool,
                     max_cells: int = MAX_CELLS // 2) -> Relief | None:
    """The hillshade of the nodes' elevations, linearly interpolated onto a grid.

    For a graph file that kept its nodes' heights but not the raster.  The grid covers
    the nodes' bounding box with ``max_cells`` on its longer side in metres (at most
    :data:`MAX_RELIEF_NODES` nodes, a seeded sample, are triangulated); Delaunay
    triangles (built in local metres, so that a degree of longitude is not taken for
    a degree of latitude) give each cell its height, NaN outside the convex hull.
    ``None`` when fewer than three nodes have a height or they all lie on a line.
    """
    from scipy.interpolate import griddata
    from scipy.spatial import QhullError

    positions = np.asarray(positions, dtype=np.float64)
    elevations = np.asarray(elevations, dtype=np.float64)
    known = np.isfinite(elevations) & np.isfinite(positions).all(axis=1)
    points, z = positions[known], elevations[known]
    if len(points) < 3:
        return None
    if len(points) > MAX_RELIEF_NODES:
        keep = np.random.default_rng(0).choice(len(points), MAX_RELIEF_NODES, replace=False)
        points, z = points[np.sort(keep)], z[np.sort(keep)]
    west, south = points.min(axis=0)
    east, north = points.max(axis=0)
    per_x, per_y = (metres_per_degree((south + north) / 2) if geographic
                    else (np.float64(1.0), np.float64(1.0)))
    width, height = (east - west) * per_x, (north - south) * per_y
    if width <= 0 or height <= 0:
        return None
    cell = max(width, height) / max_cells
    x = np.linspace(west, east, max(2, round(width / cell)))
    y = np.linspace(north, south, max(2, round(height / cell)))
    grid_x, grid_y = np.meshgrid(x, y)
    metres = points * np.array([per_x, per_y])
    try:
        heights = griddata(metres, z, (grid_x * per_x, grid_y * per_y), method="linear")
    except QhullError:  # every node on one line: no triangle, no surface
        return None
    dx = abs(x[1] - x[0]) * (metres_per_degree(y)[0] if geographic else 1.0)
    dy = abs(y[0] - y[1]) * (metres_per_degree(y)[1] if geographic else 1.0)
    return Relief(hillshade(heights, dx, dy), heights, x, y, "node elevations")


def display_range(shade: np.ndarray, least: float = MIN_CONTRAST) -> tuple[float, float]:
    """The shades drawn darkest and lightest: the 1st and 99th percentiles, at least
    ``least`` apart.  On a plain every cell is near ``cos 45° = 0.71`` and one grey
    would hide the few metres of relief an operator looks for; the stretch shows them,
    and ``least`` keeps a truly flat plane from amplifying rounding noise."""
    known = shade[np.isfinite(shade)]
    if not known.size:
        return 0.0, 1.0
    low, high = (float(v) for v in np.percentile(known, [1, 99]))
    if high - low < least:
        middle = (low + high) / 2
        low, high = middle - least / 2, middle + least / 2
    return low, high


def relief_png(relief: Relief, dark: int = 90) -> bytes:
    """``relief`` as an 8-bit grey-and-alpha PNG, north row first, stretched by
    :func:`display_range`: its darkest shade is grey level ``dark`` and its lightest
    white (a full black would hide the graph drawn over it); cells without data are
    transparent."""
    shade = relief.shade
    known = np.isfinite(shade)
    low, high = display_range(shade)
    level = np.clip((np.nan_to_num(shade) - low) / (high - low), 0.0, 1.0)
    grey = np.where(known, dark + (255 - dark) * level, 0).round()
    pixels = np.stack([grey.astype(np.uint8), np.where(known, 255, 0).astype(np.uint8)],
                      axis=-1)
    rows, cols = shade.shape
    raw = b"".join(b"\x00" + pixels[r].tobytes() for r in range(rows))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    header = struct.pack(">IIBBBBB", cols, rows, 8, 4, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))
