"""The graphs a service answers on: loaded once at start, caches warmed (thesis §1.1).

The online phase must answer a mission at once, so everything that depends on the
graph alone is done before the first request: the file is read, the all-pairs
shortest paths are computed into the in-memory cache (up to
:data:`~maneuver.problems.itinerary.paths.shortest_paths.ALL_PAIRS_MAX_NODES` nodes, as a
solve would; above it a solve computes one row per terminal and keeps them for the
next missions), and the nearest-node index for coordinates is built.

Graph files are read by :func:`maneuver.problems.itinerary.maps.read_map` (OSMnx
GraphML, OSM XML, TNTP, maneuver's own formats; ``--weight``).  A TNTP network's zone
centroids (``no_through``) are kept out of every path that does not end there.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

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
                "geographic": self.geographic, "weight": self.weight}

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
        return {**self.summary(), "nodes_list": nodes, "edges_list": edges}


def read_served_graph(path: Path, weight: str | None) -> ServedGraph:
    """Read one graph file (any format :func:`~maneuver.problems.itinerary.maps.read_map`
    reads)."""
    loaded = read_map(path, weight=weight)
    return ServedGraph(Path(path).stem, loaded.graph, str(path), bool(loaded.geographic),
                       str(loaded.weight), dict(loaded.stats),
                       no_through=tuple(loaded.no_through))


def warm(served: ServedGraph) -> ServedGraph:
    """Compute what every mission on the graph shares, before any request."""
    started = time.perf_counter()
    if served.graph.n <= ALL_PAIRS_MAX_NODES:
        shortest_paths(served.graph)
    _ = served.snapper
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
