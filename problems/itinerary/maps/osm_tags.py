"""OSM way tags on a map's edges, the off-road network, and each edge's geometry.

An off-road vehicle's planner needs more of an OSM way than its length: what kind of
way it is (``highway``), how firm a track is (``tracktype`` grade1..grade5), its
``surface`` and ``smoothness``, and its ``width`` (whether the vehicle fits).  An OSM
map (OSM XML, OSMnx GraphML) keeps them as ``edge_data`` arrays in the graph's
canonical edge order:

- ``highway``, ``tracktype``, ``surface``, ``smoothness``: numpy object arrays of
  strings, ``""`` where the way has no such tag;
- ``width``: floats in metres, NaN where the tag is absent or not a width.

Choices where one edge stands for several OSM values:

- **Parallel edges** (and opposite arcs merged by ``--undirected``): the edge kept is
  the cheapest (:func:`~maneuver.problems.itinerary.maps.mapgraph.build_map`); its
  tags are those of that file edge (on equal cost, the first in the file).
- **Merged ways**: OSMnx's simplification merges consecutive ways into one edge and
  gives a list where their tags differ, in no fixed order.  One value is chosen,
  the same whatever the list's order: for ``tracktype`` and ``smoothness`` the worst
  grade (the vehicle meets it somewhere on the edge); for ``highway`` the roughest
  off-road kind present (``path``, then ``track``, ``service``, ``unclassified``),
  else the alphabetically first; for ``surface`` the alphabetically first (surfaces
  have no total order); for ``width`` the narrowest.

``width`` accepts a number of metres with an optional ``m`` (``3``, ``3.5 m``,
``3.5m``), a decimal comma (``2,5``), and feet (``10'``, ``10 ft``, ``10'6"``);
anything else (ranges ``2-3``, lists ``3;4``, words) is NaN.

``network="off-road"`` keeps only the edges whose ``highway`` is one of
:data:`OFF_ROAD_HIGHWAYS` and drops the nodes left without an edge (the ways an
off-road vehicle drives: docs/file-formats.md, "Road maps").
"""

from __future__ import annotations

import ast
import re
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary.maps.mapgraph import WIDTH_TAG, MapGraph, number_value
from maneuver.problems.itinerary.maps.networkx_maps import map_from_networkx
from maneuver.problems.itinerary.model import Graph, NodeId

if TYPE_CHECKING:
    import networkx as nx

#: The string tags kept per edge, and the numeric one.
STRING_TAGS = ("highway", "tracktype", "surface", "smoothness")
EDGE_TAGS = (*STRING_TAGS, WIDTH_TAG)
NETWORKS = ("all", "off-road")
#: The ways an off-road vehicle drives: agricultural and forest tracks, paths, the
#: minor public roads between fields and villages, service ways (farm yards, forest
#: access).  Roughest first: the order in which a merged edge's kind is chosen.
OFF_ROAD_HIGHWAYS = ("path", "track", "service", "unclassified")
#: Grades from best to worst (the worst of a merged edge is kept).
WORST_LAST = {
    "tracktype": ("grade1", "grade2", "grade3", "grade4", "grade5"),
    "smoothness": ("excellent", "good", "intermediate", "bad", "very_bad", "horrible",
                   "very_horrible", "impassable"),
}
_METRES = re.compile(r"([0-9]+(?:[.,][0-9]+)?)\s*(?:m|metres?|meters?)?")
_FEET = re.compile(r"([0-9]+(?:\.[0-9]+)?)\s*(?:'|ft|feet)\s*(?:([0-9]+(?:\.[0-9]+)?)\s*\")?")
FOOT_M = 0.3048


def check_network(network: Any, source: str) -> str:
    """``all`` (``None``: the default) or ``off-road``, else an InputError."""
    if network is None:
        return "all"
    if network not in NETWORKS:
        raise InputError(f"unknown network; known: {', '.join(NETWORKS)}", source=source,
                         field="network", value=network)
    return str(network)


def _values(value: Any) -> list[str]:
    """The tag's values: a list (OSMnx merged ways; GraphML writes it as its repr), one
    string, or none (absent, NaN)."""
    if isinstance(value, str) and value.startswith("[") and value.endswith("]"):
        try:
            value = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            return [value]
    if isinstance(value, list | tuple | set):
        return sorted({str(v).strip() for v in value if isinstance(v, str | int | float)
                       and str(v).strip() not in ("", "nan")})
    if isinstance(value, str):
        return [value.strip()] if value.strip() else []
    return []


def tag_value(name: str, value: Any) -> str:
    """One string for tag ``name`` of an edge (module docstring), ``""`` when absent."""
    values = _values(value)
    if not values:
        return ""
    if name in WORST_LAST:
        order = WORST_LAST[name]
        graded = [v for v in values if v in order]
        if graded:
            return max(graded, key=order.index)
    if name == "highway":
        rough = [v for v in OFF_ROAD_HIGHWAYS if v in values]
        if rough:
            return rough[0]
    return values[0]


def parse_width(value: Any) -> float:
    """A ``width`` tag in metres (module docstring), NaN when it is not one; of a list
    (merged ways), the narrowest."""
    number = number_value(value, parse_strings=False)
    if number is not None:
        return number if np.isfinite(number) and number > 0 else float("nan")
    widths = []
    for text in _values(value):
        text = text.lower()
        metres = _METRES.fullmatch(text)
        feet = _FEET.fullmatch(text)
        if metres:
            widths.append(float(metres.group(1).replace(",", ".")))
        elif feet:
            widths.append(float(feet.group(1)) * FOOT_M +
                          float(feet.group(2) or 0.0) * FOOT_M / 12.0)
    widths = [w for w in widths if w > 0]
    return min(widths) if widths else float("nan")


def keep_network(raw: nx.Graph, network: str) -> nx.Graph:
    """``raw`` reduced to ``network``: ``all`` keeps it whole; ``off-road`` keeps the
    edges of :data:`OFF_ROAD_HIGHWAYS` and the nodes that still have an edge."""
    if network == "all":
        return raw
    kept = raw.copy()
    edges = raw.edges(keys=True, data=True) if raw.is_multigraph() else \
        ((u, v, None, data) for u, v, data in raw.edges(data=True))
    kept.remove_edges_from([(u, v, k) if k is not None else (u, v)
                            for u, v, k, data in edges
                            if tag_value("highway", data.get("highway"))
                            not in OFF_ROAD_HIGHWAYS])
    kept.remove_nodes_from([node for node in raw.nodes if kept.degree(node) == 0])
    return kept


def chosen_file_edges(ends: Sequence[tuple[NodeId, NodeId]], weights: np.ndarray,
                      graph: Graph, file_directed: bool) -> tuple[np.ndarray, np.ndarray]:
    """For each canonical edge of ``graph``, the file edge it was built from (the
    cheapest of those between its ends, the first on a tie), and whether that file
    edge runs head to tail."""
    n, index = max(graph.n, 1), graph.index
    tails = np.array([index[u] for u, _ in ends], dtype=np.int64)
    heads = np.array([index[v] for _, v in ends], dtype=np.int64)
    order = np.arange(len(ends))
    if graph.directed and not file_directed:  # each file edge gives both arcs
        tails, heads = np.concatenate([tails, heads]), np.concatenate([heads, tails])
        order, weights = np.concatenate([order, order]), np.concatenate([weights, weights])
    flipped = np.zeros(len(tails), dtype=bool)
    if not graph.directed:
        flipped = tails > heads
        tails, heads = np.where(flipped, heads, tails), np.where(flipped, tails, heads)
    keys = tails * n + heads
    best = np.lexsort((order, weights, keys))
    first = np.concatenate([[True], keys[best][1:] != keys[best][:-1]]) if len(best) else \
        np.zeros(0, dtype=bool)
    best = best[first]
    best = best[tails[best] != heads[best]]
    wanted = graph.edge_tails.astype(np.int64) * n + graph.edge_heads.astype(np.int64)
    at = np.searchsorted(keys[best], wanted)
    if len(wanted) and not np.array_equal(keys[best][at], wanted):
        raise AssertionError("every canonical edge comes from a file edge")
    return order[best[at]], flipped[best[at]]


def edge_tags(datas: Sequence[dict[str, Any]], chosen: np.ndarray) -> dict[str, np.ndarray]:
    """The tag arrays (module docstring) of the file edges ``chosen``."""
    tags: dict[str, np.ndarray] = {}
    for name in STRING_TAGS:
        column = np.empty(len(chosen), dtype=object)
        column[:] = [tag_value(name, datas[i].get(name)) for i in chosen.tolist()]
        tags[name] = column
    tags[WIDTH_TAG] = np.array([parse_width(datas[i].get(WIDTH_TAG))
                                for i in chosen.tolist()], dtype=np.float64)
    return tags


def _coords(geometry: Any) -> list[tuple[float, float]]:
    """The points of a LineString (shapely's, or its WKT as GraphML stores it)."""
    if hasattr(geometry, "coords"):
        return [(float(x), float(y)) for x, y, *_ in geometry.coords]
    if isinstance(geometry, str) and geometry.strip().upper().startswith("LINESTRING"):
        inside = geometry[geometry.find("(") + 1:geometry.rfind(")")]
        points = []
        for pair in inside.split(","):
            parts = pair.split()
            try:
                points.append((float(parts[0]), float(parts[1])))
            except (IndexError, ValueError):
                return []
        return points
    return []


def edge_polylines(datas: Sequence[dict[str, Any]], chosen: np.ndarray,
                   flipped: np.ndarray, graph: Graph) -> list[np.ndarray]:
    """Each canonical edge's way from tail to head in lon/lat: its ``geometry`` where
    OSMnx merged segments (the inner points; the ends are the nodes' own positions),
    else the straight segment between its end nodes."""
    positions = graph.positions
    if positions is None:
        raise ValueError("a map without positions has no edge geometry")
    lines = []
    for k, (i, flip) in enumerate(zip(chosen.tolist(), flipped.tolist(), strict=True)):
        tail = positions[graph.edge_tails[k]]
        head = positions[graph.edge_heads[k]]
        inner = _coords(datas[i].get("geometry"))[1:-1]
        if flip:
            inner.reverse()
        if len(inner) >= 1:  # a geometry stored the other way round
            first, last = np.asarray(inner[0]), np.asarray(inner[-1])
            if np.hypot(*(first - tail)) > np.hypot(*(last - tail)) + 1e-12:
                inner.reverse()
        lines.append(np.vstack([tail, *(np.asarray(p) for p in inner), head]))
    return lines


def osm_map(raw: nx.Graph, relabel: dict[Any, NodeId], *, network: Any, dem: Any,
            source: str, stats: dict[str, Any], **reading: Any) -> MapGraph:
    """The :class:`MapGraph` of an OSM graph: ``network`` kept, the tags of every edge
    beside its cost, and with ``dem`` (an elevation model's path) every edge's
    elevation profile (:mod:`~maneuver.problems.itinerary.terrain.osm_profiles`).
    ``reading``: the options of :func:`map_from_networkx`."""
    chosen_network = check_network(network, source)
    raw = keep_network(raw, chosen_network)
    if raw.number_of_edges() == 0:
        raise InputError(f"the map has no edge in network {chosen_network!r}",
                         source=source, field="network", value=chosen_network)
    import networkx as nx

    stats = {**stats, "network": chosen_network, "edge_tags": list(EDGE_TAGS),
             "road_components": nx.number_weakly_connected_components(raw)
             if raw.is_directed() else nx.number_connected_components(raw)}
    road = map_from_networkx(raw, relabel, source=source, stats=stats, **reading)
    edges = list(raw.edges(data=True))
    ends = [(relabel[u], relabel[v]) for u, v, _ in edges]
    weights = np.array([number_value(d[road.weight], parse_strings=True)
                        for _, _, d in edges], dtype=np.float64)
    datas = [d for _, _, d in edges]
    chosen, flipped = chosen_file_edges(ends, weights, road.graph, raw.is_directed())
    road.edge_data.update(edge_tags(datas, chosen))
    if dem is None:
        return road
    if not road.geographic:
        raise InputError("--dem needs a map with lon/lat positions", source=source,
                         field="dem", value=str(dem))
    from maneuver.problems.itinerary.terrain.osm_profiles import add_profiles

    return add_profiles(road, edge_polylines(datas, chosen, flipped, road.graph), dem)
