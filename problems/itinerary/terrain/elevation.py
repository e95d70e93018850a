"""Digital elevation models (GeoTIFF: SRTM, Copernicus GLO-30, HydroSHEDS, LiDAR DEMs).

The thesis plans on a 3D map whose edges carry a distance and a maximum slope
(§5.2.1); an operator brings that map as an elevation raster.  :func:`read_elevation`
reads one band with ``rasterio`` (the optional ``terrain`` extra, imported only here)
into an :class:`ElevationModel`: heights in metres as floats, **nodata as NaN** (a
hole in the survey is never land at zero metres), the affine transform from cell
indices to the raster's coordinates, and the coordinate system.

Positions leave this module as longitude/latitude (``pyproj`` converts a projected
raster, e.g. a UTM LiDAR tile), and ground distances are geodesic metres on the WGS84
ellipsoid (``pyproj.Geod``), whatever the raster's own units.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from maneuver.errors import InputError, MissingDependencyError

DEM_SUFFIXES = (".tif", ".tiff", ".geotiff")
#: Fractional cell coordinates this close to an integer are that integer: a sample at
#: a cell centre reads that cell alone, even when a neighbour is a hole, and a node on
#: the raster's last row is on it (positions are kept to 1e-7 degree, about 1e-4 of a
#: 3-arc-second cell).
SNAP_TO_CELL = 1e-3


def optional_module(name: str, component: str) -> Any:
    """``rasterio`` or ``pyproj``, or a clear error naming the ``terrain`` extra."""
    try:
        return importlib.import_module(name)
    except ImportError:
        raise MissingDependencyError(component, name, "terrain") from None


@dataclass(frozen=True, eq=False)
class ElevationModel:
    """Heights of a raster (``rows x cols`` metres, NaN where there is no data).

    ``transform`` is the raster's affine ``(a, b, c, d, e, f)``: the corner of cell
    ``(row, col)`` is at ``x = a*col + b*row + c``, ``y = d*col + e*row + f``, so its
    centre is at ``col + 0.5``, ``row + 0.5``.  ``crs`` is the coordinate system as
    rasterio names it (``EPSG:4326``, or WKT); ``geographic`` says the raster's own
    coordinates are already longitude/latitude degrees.  ``row_offset`` and
    ``col_offset`` place a window (``--bbox``) in the full raster, so that node ids
    name the file's own cells.
    """

    heights: np.ndarray
    transform: tuple[float, float, float, float, float, float]
    crs: str
    geographic: bool
    source: str
    row_offset: int = 0
    col_offset: int = 0
    full_shape: tuple[int, int] = (0, 0)

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of the window read."""
        rows, cols = self.heights.shape
        return int(rows), int(cols)

    def cell_xy(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Raster coordinates of fractional cell positions (``0, 0``: the centre of the
        first cell)."""
        a, b, c, d, e, f = self.transform
        col = np.asarray(cols, dtype=np.float64) + 0.5
        row = np.asarray(rows, dtype=np.float64) + 0.5
        return a * col + b * row + c, d * col + e * row + f

    def xy_cell(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fractional ``(row, col)`` of raster coordinates (inverse of :meth:`cell_xy`)."""
        a, b, c, d, e, f = self.transform
        det = a * e - b * d
        dx = np.asarray(x, dtype=np.float64) - c
        dy = np.asarray(y, dtype=np.float64) - f
        col = (e * dx - b * dy) / det - 0.5
        row = (-d * dx + a * dy) / det - 0.5
        return row, col

    def lonlat(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Longitude/latitude of raster coordinates."""
        if self.geographic:
            return np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        transformer = _transformer(self.crs, "EPSG:4326")
        lon, lat = transformer.transform(x, y)
        return np.asarray(lon, dtype=np.float64), np.asarray(lat, dtype=np.float64)

    def to_xy(self, lon: np.ndarray, lat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Raster coordinates of longitude/latitude points."""
        if self.geographic:
            return np.asarray(lon, dtype=np.float64), np.asarray(lat, dtype=np.float64)
        transformer = _transformer("EPSG:4326", self.crs)
        x, y = transformer.transform(lon, lat)
        return np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)

    def sample_cells(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Bilinear heights at fractional cell positions; NaN off the raster and
        wherever a cell that weighs in is a hole (no height is made up)."""
        heights = self.heights
        n_rows, n_cols = heights.shape
        rows = np.asarray(rows, dtype=np.float64)
        cols = np.asarray(cols, dtype=np.float64)
        rows = np.where(np.abs(rows - np.round(rows)) < SNAP_TO_CELL, np.round(rows), rows)
        cols = np.where(np.abs(cols - np.round(cols)) < SNAP_TO_CELL, np.round(cols), cols)
        outside = (rows < 0) | (cols < 0) | (rows > n_rows - 1) | (cols > n_cols - 1)
        r0 = np.clip(np.floor(rows), 0, max(n_rows - 1, 0)).astype(np.int64)
        c0 = np.clip(np.floor(cols), 0, max(n_cols - 1, 0)).astype(np.int64)
        dr = np.where(outside, 0.0, rows - r0)
        dc = np.where(outside, 0.0, cols - c0)
        r1 = np.minimum(r0 + 1, n_rows - 1)
        c1 = np.minimum(c0 + 1, n_cols - 1)
        total = np.zeros(rows.shape)
        hole = outside.copy()
        for rr, cc, weight in ((r0, c0, (1 - dr) * (1 - dc)), (r0, c1, (1 - dr) * dc),
                               (r1, c0, dr * (1 - dc)), (r1, c1, dr * dc)):
            value = heights[rr, cc]
            used = weight > 0
            hole |= used & np.isnan(value)
            total += np.where(used, weight * np.nan_to_num(value), 0.0)
        return np.where(hole, np.nan, total)

    def sample_lonlat(self, lon: np.ndarray, lat: np.ndarray) -> np.ndarray:
        """Bilinear heights at longitude/latitude points (NaN: off the raster, a hole)."""
        x, y = self.to_xy(lon, lat)
        rows, cols = self.xy_cell(x, y)
        return self.sample_cells(rows, cols)

    def cell_size_m(self) -> float:
        """The mean ground size of a cell, metres (the sampling step along edges)."""
        rows, cols = self.shape
        mid_r, mid_c = np.array([rows / 2.0]), np.array([cols / 2.0])
        x0, y0 = self.cell_xy(mid_r, mid_c)
        x1, y1 = self.cell_xy(mid_r, mid_c + 1)
        x2, y2 = self.cell_xy(mid_r + 1, mid_c)
        lon, lat = self.lonlat(np.concatenate([x0, x1, x2]), np.concatenate([y0, y1, y2]))
        across = geodesic_m(lon[:1], lat[:1], lon[1:2], lat[1:2])[0]
        down = geodesic_m(lon[:1], lat[:1], lon[2:3], lat[2:3])[0]
        return float(math.sqrt(across * down))


def _transformer(source_crs: str, target_crs: str) -> Any:
    pyproj = optional_module("pyproj", "a projected elevation model")
    return pyproj.Transformer.from_crs(source_crs, target_crs, always_xy=True)


def geodesic_m(lon1: np.ndarray, lat1: np.ndarray, lon2: np.ndarray,
               lat2: np.ndarray) -> np.ndarray:
    """Geodesic distances on the WGS84 ellipsoid, metres (``pyproj.Geod.inv``)."""
    pyproj = optional_module("pyproj", "ground distances on an elevation model")
    geod = pyproj.Geod(ellps="WGS84")
    _, _, distance = geod.inv(np.asarray(lon1, dtype=np.float64),
                              np.asarray(lat1, dtype=np.float64),
                              np.asarray(lon2, dtype=np.float64),
                              np.asarray(lat2, dtype=np.float64))
    return np.asarray(distance, dtype=np.float64)


def is_dem_file(path: Path) -> bool:
    """Whether ``path`` names a GeoTIFF elevation model (by its suffix)."""
    return path.name.lower().endswith(DEM_SUFFIXES)


def check_bbox(bbox: Any, source: str | None = None) -> tuple[float, float, float, float]:
    """``(west, south, east, north)`` degrees, checked (``--bbox``, ``bbox=``)."""
    if not isinstance(bbox, list | tuple) or len(bbox) != 4 or any(
            isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v)
            for v in bbox):
        raise InputError("expected four numbers: west, south, east, north (degrees)",
                         source=source, field="bbox", value=bbox)
    west, south, east, north = (float(v) for v in bbox)
    if not (-180 <= west < east <= 180 and -90 <= south < north <= 90):
        raise InputError("expected west < east in [-180, 180] and south < north in "
                         "[-90, 90]", source=source, field="bbox", value=list(bbox))
    return west, south, east, north


def read_elevation(path: str | Path, bbox: Any = None, band: int = 1) -> ElevationModel:
    """Read band ``band`` of a GeoTIFF (the window ``bbox`` of it, when given)."""
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise InputError("file not found", source=source)
    rasterio = optional_module("rasterio", f"reading {source} (an elevation model)")
    window_box = None if bbox is None else check_bbox(bbox, source)
    try:
        with rasterio.open(path) as dataset:
            return _read_dataset(dataset, window_box, band, source)
    except InputError:
        raise
    except Exception as error:  # a bad raster is bad input, never a traceback
        raise InputError(f"cannot read the elevation model: {type(error).__name__}: "
                         f"{error}", source=source) from None


def _read_dataset(dataset: Any, bbox: tuple[float, float, float, float] | None, band: int,
                  source: str) -> ElevationModel:
    if dataset.crs is None:
        raise InputError("the raster has no coordinate system (a GeoTIFF with a CRS is "
                         "needed to place it on the Earth)", source=source, field="crs")
    if not 1 <= band <= dataset.count:
        raise InputError(f"the raster has {dataset.count} band(s)", source=source,
                         field="band", value=band)
    crs = dataset.crs.to_string()
    geographic = bool(dataset.crs.is_geographic)
    rows, cols = dataset.height, dataset.width
    row_off = col_off = 0
    window = None
    if bbox is not None:
        window, row_off, col_off = _window(dataset, bbox, crs, geographic, source)
        rows, cols = int(window.height), int(window.width)
    data = dataset.read(band, window=window, masked=True)
    heights = np.ma.filled(data.astype(np.float64), np.nan)
    heights[~np.isfinite(heights)] = np.nan
    full = dataset.transform
    a, b, c, d, e, f = full.a, full.b, full.c, full.d, full.e, full.f
    c, f = a * col_off + b * row_off + c, d * col_off + e * row_off + f
    if rows < 2 or cols < 2:
        raise InputError("the window holds fewer than 2 x 2 cells", source=source,
                         field="bbox", value=list(bbox) if bbox else None)
    return ElevationModel(heights=heights, transform=(a, b, c, d, e, f), crs=crs,
                          geographic=geographic, source=source, row_offset=row_off,
                          col_offset=col_off, full_shape=(dataset.height, dataset.width))


def _window(dataset: Any, bbox: tuple[float, float, float, float], crs: str,
            geographic: bool, source: str) -> tuple[Any, int, int]:
    """The raster window covering ``bbox`` (whole cells), refused when empty."""
    west, south, east, north = bbox
    xs = np.array([west, east, west, east])
    ys = np.array([south, south, north, north])
    if not geographic:
        transformer = _transformer("EPSG:4326", crs)
        xs, ys = (np.asarray(v) for v in transformer.transform(xs, ys))
    inverse = ~dataset.transform
    cols, rows = zip(*(inverse @ (float(x), float(y)) for x, y in zip(xs, ys, strict=True)),
                     strict=True)
    c0 = max(0, math.floor(min(cols)))
    c1 = min(dataset.width, math.ceil(max(cols)))
    r0 = max(0, math.floor(min(rows)))
    r1 = min(dataset.height, math.ceil(max(rows)))
    if c1 - c0 < 2 or r1 - r0 < 2:
        raise InputError("the box does not overlap the raster by 2 x 2 cells",
                         source=source, field="bbox", value=list(bbox))
    windows = importlib.import_module("rasterio.windows")
    return windows.Window(c0, r0, c1 - c0, r1 - r0), r0, c0
