"""What a terrain map adds to the pictures of a walk: its nodes' elevations, its edges'
slopes, and the relief to draw under it (docs/pictures.md).

The thesis' planner reads an edge's distance and its maximum slope (§5.2.1), so a walk
on a terrain map is checked by those: the picture colours each step by its edge's
``max_slope`` and draws the elevation profile beside the map, and the GeoJSON gives
every vertex its height and the walk its gain, loss and steepest slope.  They come
from the map's own per-node and per-edge arrays (``MapGraph.node_data`` /
``edge_data``: a ``.tif`` map, or the node-link JSON ``maneuver import DEM.tif`` writes).
The relief comes from the elevation model (the ``.tif`` map itself, or ``--dem FILE``
for any lon/lat map), else from the nodes' elevations
(:mod:`maneuver.problems.itinerary.terrain.relief`).

``maneuver solve`` hands the problem only the mission, so :func:`solved_terrain`
reads the map file again (the same reader, the same ``--weight``) and keeps its
arrays only when the graph read is the graph solved on; the last one read is kept for
the GeoJSON written after the picture.
"""

from __future__ import annotations

import itertools
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary.model import Graph
from maneuver.problems.itinerary.pictures.walk import Walk

#: The share of the graph's extent read around it from a ``--dem`` raster.
DEM_MARGIN = 0.05


@dataclass(frozen=True, eq=False)
class MapTerrain:
    """A terrain map's facts, in the graph's node order and canonical edge order:
    ``elevation`` (metres per node, NaN unknown; ``None`` on a map without heights),
    ``edge_data`` (``length`` 3-D metres, ``gain`` / ``loss`` metres tail to head,
    ``max_slope`` degrees) and the :class:`~maneuver.problems.itinerary.terrain.relief.Relief`
    to draw (``None``: none known, or not asked for)."""

    elevation: np.ndarray | None
    edge_data: dict[str, np.ndarray] = field(default_factory=dict)
    relief: Any = None

    @property
    def has_elevation(self) -> bool:
        """Whether the nodes carry heights (the slope colours and the profile need them)."""
        return self.elevation is not None and bool(np.isfinite(self.elevation).any())


@dataclass(frozen=True)
class WalkTerrain:
    """The terrain along a walk, per step ``i`` (``path[i] -> path[i + 1]``): the edge's
    ``max_slope`` (degrees, NaN unknown), ``gain`` / ``loss`` in the walk's direction
    and ``length`` (3-D metres when the map has them, else the ground distance), and
    per vertex its ``elevation``."""

    elevation: np.ndarray
    slopes: np.ndarray
    gains: np.ndarray
    losses: np.ndarray
    lengths: np.ndarray

    @property
    def distances_km(self) -> np.ndarray:
        """Distance from the start to each vertex, km (``0`` first)."""
        return np.concatenate([[0.0], np.cumsum(self.lengths)]) / 1000.0

    def summary(self) -> dict[str, float | None]:
        """``gain``, ``loss`` (metres) and ``max_slope`` (degrees) of the whole walk."""
        def total(values: np.ndarray) -> float | None:
            known = values[np.isfinite(values)]
            return round(float(known.sum()), 3) if known.size else None

        slopes = self.slopes[np.isfinite(self.slopes)]
        return {"gain": total(self.gains), "loss": total(self.losses),
                "max_slope": round(float(slopes.max()), 3) if slopes.size else None}


def edge_lookup(graph: Graph) -> dict[tuple[int, int], tuple[int, bool]]:
    """``(tail, head) -> (canonical edge k, whether the step runs tail to head)``; an
    undirected edge is found from both ends."""
    lookup: dict[tuple[int, int], tuple[int, bool]] = {}
    for k, (t, h) in enumerate(zip(graph.edge_tails.tolist(), graph.edge_heads.tolist(),
                                   strict=True)):
        lookup[(t, h)] = (k, True)
        if not graph.directed:
            lookup.setdefault((h, t), (k, False))
    return lookup


def _ground_m(positions: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Great-circle metres between positions read as lon/lat (spherical, 6371 km)."""
    lon1, lat1 = np.radians(positions[a, 0]), np.radians(positions[a, 1])
    lon2, lat2 = np.radians(positions[b, 0]), np.radians(positions[b, 1])
    h = (np.sin((lat2 - lat1) / 2) ** 2
         + np.cos(lat1) * np.cos(lat2) * np.sin((lon2 - lon1) / 2) ** 2)
    return 2 * 6371008.8 * np.arcsin(np.sqrt(np.clip(h, 0.0, 1.0)))


def walk_terrain(graph: Graph, walk: Walk, terrain: MapTerrain) -> WalkTerrain | None:
    """The terrain along ``walk`` (``None`` when the map has no heights)."""
    if not terrain.has_elevation or terrain.elevation is None:
        return None
    path = np.asarray(walk.path, dtype=np.int64)
    steps = len(path) - 1
    lookup = edge_lookup(graph) if steps else {}
    found = [lookup.get((a, b), (-1, True)) for a, b in itertools.pairwise(path.tolist())]
    ks = np.array([k for k, _ in found], dtype=np.int64)
    forward = np.array([f for _, f in found], dtype=bool)
    data = terrain.edge_data

    def per_step(name: str) -> np.ndarray:
        values = data.get(name)
        if values is None or not steps:
            return np.full(steps, np.nan)
        return np.where(ks >= 0, np.asarray(values, dtype=np.float64)[np.maximum(ks, 0)],
                        np.nan)

    gain, loss = per_step("gain"), per_step("loss")
    lengths = per_step("length")
    if graph.positions is not None and steps:
        lengths = np.where(np.isfinite(lengths), lengths,
                           _ground_m(np.asarray(graph.positions), path[:-1], path[1:]))
    return WalkTerrain(elevation=np.asarray(terrain.elevation, dtype=np.float64)[path],
                       slopes=per_step("max_slope"), gains=np.where(forward, gain, loss),
                       losses=np.where(forward, loss, gain), lengths=lengths)


def _same_graph(a: Graph, b: Graph) -> bool:
    return (a.node_ids == b.node_ids and a.directed == b.directed
            and np.array_equal(a.edge_tails, b.edge_tails)
            and np.array_equal(a.edge_heads, b.edge_heads))


def graph_bbox(graph: Graph, margin: float = DEM_MARGIN) -> list[float]:
    """``[west, south, east, north]`` of the positions, widened by ``margin`` of the
    extent on each side (kept in lon/lat range): the window read from a ``--dem``."""
    positions = np.asarray(graph.positions, dtype=np.float64)
    low, high = positions.min(axis=0), positions.max(axis=0)
    pad = np.maximum((high - low) * margin, 1e-4)
    west, south = np.maximum(low - pad, [-180.0, -90.0])
    east, north = np.minimum(high + pad, [180.0, 90.0])
    return [float(west), float(south), float(east), float(north)]


def dem_relief(dem: Path, graph: Graph) -> Any:
    """The hillshade of the elevation model ``dem`` over the graph's extent."""
    from maneuver.problems.itinerary.terrain.elevation import read_elevation
    from maneuver.problems.itinerary.terrain.relief import model_relief

    if graph.positions is None:
        raise InputError("the graph has no node positions to lay the elevation model "
                         "under", source=str(dem), field="--dem")
    return model_relief(read_elevation(dem, bbox=graph_bbox(graph)))


def map_terrain(mapped: Any, graph: Graph, *, map_path: Path | None = None,
                dem: Path | None = None, relief: bool = True) -> MapTerrain | None:
    """The terrain of ``mapped`` (a :class:`~maneuver.problems.itinerary.maps.MapGraph`
    read from ``map_path``, or ``None``) for ``graph``, the graph drawn.

    Heights and slopes come from ``mapped`` when it is ``graph``; the relief from
    ``dem``, else from ``map_path`` when it is an elevation model, else from the nodes'
    heights.  ``None`` when there is nothing of a terrain to draw.
    """
    from maneuver.problems.itinerary.terrain.elevation import is_dem_file
    from maneuver.problems.itinerary.terrain.relief import scattered_relief

    elevation, edge_data = None, {}
    if mapped is not None and _same_graph(mapped.graph, graph):
        elevation = mapped.node_data.get("elevation")
        edge_data = dict(mapped.edge_data)
    shading = None
    if relief and dem is not None:
        shading = dem_relief(dem, graph)
    elif relief and map_path is not None and is_dem_file(map_path) and elevation is not None:
        shading = dem_relief(map_path, graph)
    elif relief and elevation is not None and graph.positions is not None:
        geographic = bool(getattr(mapped, "geographic", False))
        shading = scattered_relief(np.asarray(graph.positions), elevation, geographic)
    if elevation is None and shading is None:
        return None
    return MapTerrain(elevation=elevation, edge_data=edge_data, relief=shading)


_last: list[tuple[Any, tuple[Any, ...], MapTerrain | None]] = []


def solved_terrain(graph: Graph, files: Sequence[Any], options: dict[str, Any]
                   ) -> MapTerrain | None:
    """The terrain of the map ``maneuver solve`` read: ``files[0]`` when a graph file
    came with an instance file, read again as it was (``--weight``), with ``--dem``.

    A mission file (one file) or a map without heights has none unless ``--dem`` is
    given.  The last answer is kept for the same graph (the picture, then the GeoJSON).
    """
    dem = Path(options["dem"]) if options.get("dem") is not None else None
    key = (tuple(str(f) for f in files), None if dem is None else str(dem),
           options.get("weight"))
    if _last and _last[0][0]() is graph and _last[0][1] == key:
        return _last[0][2]
    mapped, map_path = None, None
    if len(files) >= 2:
        map_path = Path(files[0])
        if _may_carry_terrain(map_path):
            from maneuver.problems.itinerary.maps.loading import read_map

            mapped = read_map(map_path, weight=options.get("weight"))
    terrain = (map_terrain(mapped, graph, map_path=map_path, dem=dem)
               if mapped is not None or dem is not None else None)
    _last[:] = [(weakref.ref(graph), key, terrain)]
    return terrain


def _may_carry_terrain(path: Path) -> bool:
    """An elevation model, or a node-link JSON (``maneuver import DEM.tif`` writes one);
    other formats carry no heights, and reading them again would only cost time."""
    from maneuver.problems.itinerary.formats.graph_formats import JSON_SUFFIXES
    from maneuver.problems.itinerary.terrain.elevation import is_dem_file

    return is_dem_file(path) or path.name.lower().endswith(JSON_SUFFIXES)
