"""The graphs a service answers on: loaded once at start, caches warmed (thesis §1.1).

The online phase must answer a mission at once, so everything that depends on the
graph alone is done before the first request: the file is read, the all-pairs
shortest paths are computed into the in-memory cache (up to
:data:`~maneuver.problems.itinerary.paths.shortest_paths.ALL_PAIRS_MAX_NODES` nodes, as a
solve would; above it a solve computes one row per terminal and keeps them for the
next missions), and the nearest-node index for coordinates is built.

Graph files are read by :func:`maneuver.problems.itinerary.maps.read_map` (OSMnx
GraphML, OSM XML, TNTP, maneuver's own formats, a GeoTIFF elevation model;
``--weight``).  A TNTP network's zone centroids (``no_through``) are kept out of every
path that does not end there.

A terrain graph (an elevation model, or the JSON ``maneuver import DEM.tif`` writes)
keeps its nodes' elevations and its edges' maximum slopes, the facts the thesis'
planner reads per edge (§5.2.1), so that the operator page can colour a walk by
slope; its hillshade (:mod:`maneuver.problems.itinerary.terrain.relief`) is shaded
while warming, from the raster when the graph is one, else from the nodes' heights.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from maneuver.errors import ConfigError
from maneuver.problems.itinerary.maps import Snapper, read_map
from maneuver.problems.itinerary.model import Graph
from maneuver.problems.itinerary.paths.shortest_paths import ALL_PAIRS_MAX_NODES, shortest_paths

__all__ = ["ServedGraph", "load_graphs", "read_served_graph",
           "served_graph", "warm"]

@dataclass
class ServedGraph:
    """One graph of the service, named by its file stem."""

    name: str
    graph: Graph
    source: str
    geographic: bool = False
    weight: str = "weight"
    stats: dict[str, Any] = field(default_factory=dict)
    warm_seconds: float = 0.0
    no_through: tuple[Any, ...] = ()
    node_data: dict[str, Any] = field(default_factory=dict)
    edge_data: dict[str, Any] = field(default_factory=dict)

    @property
    def terrain(self) -> bool:
        """Whether the nodes carry elevations (a terrain graph)."""
        return "elevation" in self.node_data and self.graph.positions is not None

    @cached_property
    def relief(self) -> Any:
        """The hillshade under the graph (a ``Relief``), ``None`` off a terrain graph."""
        if not self.terrain:
            return None
        from maneuver.problems.itinerary.pictures.terrain import dem_relief
        from maneuver.problems.itinerary.terrain.elevation import is_dem_file
        from maneuver.problems.itinerary.terrain.relief import scattered_relief

        if is_dem_file(Path(self.source)):
            return dem_relief(Path(self.source), self.graph)
        return scattered_relief(self.graph.positions, self.node_data["elevation"],
                                self.geographic)

    @cached_property
    def relief_png(self) -> bytes | None:
        """:attr:`relief` as a PNG (``None`` without one)."""
        from maneuver.problems.itinerary.terrain.relief import relief_png

        return None if self.relief is None else relief_png(self.relief)

    @cached_property
    def snapper(self) -> Snapper | None:
        """The nearest-node index (``None`` without positions)."""
        if self.graph.positions is None:
            return None
        return Snapper(self.graph, self.geographic)

    def summary(self) -> dict[str, Any]:
        """``{"name", "nodes", "edges", ...}`` for ``GET /v1/graphs``."""
        return {"name": self.name, "nodes": self.graph.n, "edges": self.graph.m,
                "directed": self.graph.directed, "positions": self.graph.positions is not None,
                "geographic": self.geographic, "weight": self.weight,
                "terrain": self.terrain}

    def drawing(self) -> dict[str, Any]:
        """Nodes with positions and edges as node ids, for the operator page."""
        graph = self.graph
        ids = graph.node_ids
        positions = graph.positions
        nodes = [{"id": node, "x": None if positions is None else float(positions[i, 0]),
                  "y": None if positions is None else float(positions[i, 1])}
                 for i, node in enumerate(ids)]
        edges = [[ids[t], ids[h], float(w)] for t, h, w in
                 zip(graph.edge_tails, graph.edge_heads, graph.edge_weights, strict=True)]
        drawn = {**self.summary(), "nodes_list": nodes, "edges_list": edges}
        if self.terrain:
            drawn["terrain_data"] = self.terrain_drawing()
        return drawn

    def terrain_drawing(self) -> dict[str, Any]:
        """Per node its ``elevation`` and per edge (``edges_list`` order) its
        ``max_slope``, ``gain`` and ``loss`` (tail to head; ``null`` unknown), and the
        relief's ``relief_bounds`` ``[west, south, east, north]`` (``null`` when none
        could be shaded)."""
        def numbers(values: Any) -> list[float | None]:
            return [None if not math.isfinite(v) else round(v, 3)
                    for v in np.asarray(values, dtype=np.float64).tolist()]

        edges = {name: None if self.edge_data.get(name) is None
                 else numbers(self.edge_data[name]) for name in ("max_slope", "gain", "loss")}
        relief = self.relief
        return {"elevation": numbers(self.node_data["elevation"]), **edges,
                "relief_bounds": None if relief is None else list(relief.bounds)}


def read_served_graph(path: Path, weight: str | None) -> ServedGraph:
    """Read one graph file (any format :func:`~maneuver.problems.itinerary.maps.read_map`
    reads)."""
    loaded = read_map(path, weight=weight)
    return ServedGraph(Path(path).stem, loaded.graph, str(path), bool(loaded.geographic),
                       str(loaded.weight), dict(loaded.stats),
                       no_through=tuple(loaded.no_through),
                       node_data=dict(loaded.node_data), edge_data=dict(loaded.edge_data))


def warm(served: ServedGraph) -> ServedGraph:
    """Compute what every mission on the graph shares, before any request."""
    started = time.perf_counter()
    if served.graph.n <= ALL_PAIRS_MAX_NODES:
        shortest_paths(served.graph)
    _ = served.snapper
    _ = served.relief_png  # the hillshade, shaded once for every page that loads the graph
    served.warm_seconds = time.perf_counter() - started
    return served


def load_graphs(paths: tuple[Path, ...] | list[Path], weight: str | None) -> dict[str,
                                                                                  ServedGraph]:
    """Every graph by file stem, loaded and warmed; two files of one stem are refused."""
    graphs: dict[str, ServedGraph] = {}
    for path in paths:
        served = read_served_graph(Path(path), weight)
        if served.name in graphs:
            raise ConfigError(f"two graph files named {served.name!r} (a graph is named by "
                              f"its file stem): {graphs[served.name].source} and {path}",
                              source="maneuver serve", field="--graph", value=str(path))
        graphs[served.name] = warm(served)
    return graphs


def served_graph(name: str, graph: Graph, geographic: bool = False) -> ServedGraph:
    """A graph already in memory (tests, the load benchmark), warmed."""
    return warm(ServedGraph(name, graph, f"<{name}>", geographic))
