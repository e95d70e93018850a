"""A road map as maneuver reads it: the graph plus what the file said about it.

A road-map file carries more than a :class:`~maneuver.problems.itinerary.model.Graph`
holds: which edge attribute was taken as the cost, how many parallel edges were
reduced to the cheapest (OSMnx graphs are MultiDiGraphs), whether the positions are
longitude/latitude (snapping then measures great-circle metres), and which nodes a
path may not pass through (TNTP zone centroids).  :class:`MapGraph` keeps all of it
beside the graph so the CLI, the service and the tests can report it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary.model import Graph, NodeId

#: The one OSM way tag a map keeps as a number (metres; NaN where the way does not
#: say); the others are strings (:mod:`.osm_tags`).
WIDTH_TAG = "width"


@dataclass(frozen=True)
class MapGraph:
    """A graph read from a map file and the facts of the reading.

    ``weight`` is the edge attribute (or TNTP column) used as the cost; ``stats``
    holds ``format``, ``nodes``, ``edges`` (after reduction), ``edges_in_file``,
    ``parallel_edges_dropped`` (only the cheapest of parallel edges can lie on a
    shortest path, so the others are dropped), ``self_loops_dropped`` and, where a
    default was chosen, ``weight_default`` saying why.  ``geographic`` is true when
    positions are ``(lon, lat)`` degrees.  ``no_through`` lists nodes a path must not
    pass through unless it starts or ends there (TNTP zones below
    ``<FIRST THRU NODE>``).

    ``node_data`` and ``edge_data`` hold per-node and per-edge arrays a terrain
    gives beside the cost (``elevation``; ``length``, ``gain``, ``loss``,
    ``max_slope``, OSM tags...), edge arrays in the graph's canonical edge order
    (``graph.edge_tails[k]``-``graph.edge_heads[k]``, arcs on a directed graph).
    """

    graph: Graph
    weight: str
    stats: dict[str, Any] = field(default_factory=dict, compare=False)
    geographic: bool = False
    no_through: tuple[NodeId, ...] = ()
    node_data: dict[str, np.ndarray] = field(default_factory=dict, compare=False)
    edge_data: dict[str, np.ndarray] = field(default_factory=dict, compare=False)


def number_value(value: Any, *, parse_strings: bool) -> float | None:
    """``value`` as a float, or ``None`` when it is not a number.

    Bools are not numbers here (``True`` would silently cost 1); strings count only
    when ``parse_strings`` (OSMnx writes every attribute as a GraphML string).
    """
    if isinstance(value, bool | np.bool_):
        return None
    if isinstance(value, int | float | np.integer | np.floating):
        try:
            return float(value)
        except OverflowError:
            return math.inf
    if parse_strings and isinstance(value, str):
        try:
            return float(value.strip())
        except ValueError:
            return None
    return None


def lonlat_in_range(positions: np.ndarray | None) -> bool:
    """Whether every position could be a ``(lon, lat)`` pair in degrees."""
    if positions is None or not len(positions):
        return False
    return bool(np.all(np.abs(positions[:, 0]) <= 180) and np.all(np.abs(positions[:, 1]) <= 90))


def check_lonlat_positions(nodes: Sequence[NodeId], positions: Any, source: str | None,
                           prefix: str | None = None) -> None:
    """A map read as lon/lat must hold degrees: name the first node out of range in the
    map file (snapping a mission later would otherwise blame the mission).  The field
    is ``x``/``y`` (GraphML attributes), or ``{prefix}[k].pos[i]`` for node-link data
    whose k-th node is out of range."""
    array = np.asarray(positions, dtype=np.float64)
    bad = np.flatnonzero((np.abs(array[:, 0]) > 180) | (np.abs(array[:, 1]) > 90))
    if bad.size:
        k = int(bad[0])
        lon, lat = float(array[k, 0]), float(array[k, 1])
        field, value, limit = ("y", lat, 90) if abs(lat) > 90 else ("x", lon, 180)
        name = "latitude" if field == "y" else "longitude"
        raise InputError(f"node {nodes[k]!r}: the map is lon/lat but its {name} is not in "
                         f"[-{limit}, {limit}]", source=source,
                         field=f"{prefix}[{k}].pos[{'xy'.index(field)}]" if prefix else field,
                         value=value)


def build_map(nodes: Sequence[NodeId], edges: Sequence[tuple[NodeId, NodeId, float]], *,
              file_directed: bool, directed: bool | None, positions: Any, source: str,
              weight: str, stats: dict[str, Any], geographic: bool,
              no_through: Sequence[NodeId] = ()) -> MapGraph:
    """Build the :class:`MapGraph` and count what the reduction dropped.

    ``edges`` are the file's edges with their weights already checked; reading an
    undirected file as directed gives both arcs of each edge, reading a directed file
    as undirected merges opposite arcs (the cheaper is kept, as for parallel edges).
    """
    if geographic and positions is not None:
        check_lonlat_positions(nodes, positions, source)
    target = file_directed if directed is None else directed
    loops = sum(1 for u, v, _ in edges if u == v)
    pairs = {(u, v) if file_directed else frozenset((u, v)) for u, v, _ in edges if u != v}
    parallel = len(edges) - loops - len(pairs)
    oriented = list(edges)
    if target and not file_directed:
        oriented += [(v, u, w) for u, v, w in edges]
    graph = Graph.from_edges(nodes, oriented, directed=target, positions=positions,
                             source=source)
    merged = len(pairs) - graph.m if file_directed and not target else 0
    full = {**stats, "nodes": graph.n, "edges": graph.m, "edges_in_file": len(edges),
            "parallel_edges_dropped": parallel, "self_loops_dropped": loops,
            "directed": target, "file_directed": file_directed, "weight": weight}
    if merged:
        full["opposite_arcs_merged"] = merged
    known = set(graph.node_ids)
    for node in no_through:
        if node not in known:
            raise InputError("a no-through node is not in the graph", source=source,
                             field="no_through", value=node)
    return MapGraph(graph=graph, weight=weight, stats=full, geographic=geographic,
                    no_through=tuple(no_through))


def checked_weight(value: Any, u: NodeId, v: NodeId, weight: str, source: str, *,
                   parse_strings: bool, hint: str = "") -> float:
    """The cost of edge ``u``-``v`` from its ``weight`` attribute, or an InputError."""
    number = number_value(value, parse_strings=parse_strings)
    if number is None:
        raise InputError(f"edge {u!r}-{v!r}: {weight!r} must be a number{hint}",
                         source=source, field=weight, value=value)
    if not math.isfinite(number) or number < 0:
        raise InputError(f"edge {u!r}-{v!r}: {weight!r} must be finite and >= 0",
                         source=source, field=weight, value=value)
    return number
