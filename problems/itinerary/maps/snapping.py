"""Snapping points to graph nodes: a mission given as coordinates.

An operator clicks on a map, a vehicle knows its GPS fix: the online phase (thesis
§1.1) receives points, not node ids.  Each point goes to the nearest node, and the
answer says which node and how far, so a point far off the graph is visible.

:class:`Snapper` builds one k-d tree per graph (build it once and reuse it).  For
lon/lat positions the tree holds 3-D unit vectors, whose Euclidean (chord) nearest
neighbour is the great-circle nearest neighbour; the chord is turned into metres on
a sphere of the Earth's mean radius (error below 0.5 % against the ellipsoid).
Planar positions use the Euclidean distance in the graph's own units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary.maps.mapgraph import lonlat_in_range
from maneuver.problems.itinerary.model import Graph, NodeId

EARTH_RADIUS_M = 6_371_008.8
"""Mean Earth radius (IUGG), metres."""


@dataclass(frozen=True)
class Snap:
    """The node nearest a point: its id, its index in the graph, the distance
    (metres for lon/lat graphs, the graph's units otherwise)."""

    node: NodeId
    index: int
    distance: float


def _unit_vectors(lonlat: np.ndarray) -> np.ndarray:
    lon = np.radians(lonlat[:, 0])
    lat = np.radians(lonlat[:, 1])
    return np.column_stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon),
                            np.sin(lat)])


#: The largest coordinate a point may have: far beyond any map (1e15 metres), and far
#: below where squared distances overflow a double (about 1e154), so the nearest-node
#: query always has an answer.
MAX_COORDINATE = 1e15


def point_problem(point: Any, geographic: bool) -> str | None:
    """Why ``point`` is not a usable ``[x, y]`` (``[lon, lat]``) pair, or ``None``."""
    if not isinstance(point, list | tuple | np.ndarray) or len(point) != 2:
        return "a point must be a pair [x, y] ([lon, lat] on a geographic map)"
    for value in point:
        if isinstance(value, bool | np.bool_) or not isinstance(
                value, int | float | np.integer | np.floating):
            return "a point's coordinates must be numbers"
        if isinstance(value, int | np.integer) and not -MAX_COORDINATE <= value <= \
                MAX_COORDINATE:  # compared as an int: float() of a 400-digit int overflows
            return f"a point's coordinates must be within +-{MAX_COORDINATE:g}"
        if not math.isfinite(float(value)):
            return "a point's coordinates must be finite"
        if abs(float(value)) > MAX_COORDINATE:
            return f"a point's coordinates must be within +-{MAX_COORDINATE:g}"
    if geographic:
        lon, lat = float(point[0]), float(point[1])
        if not -90 <= lat <= 90:
            return "latitude (second value) must be in [-90, 90]"
        if not -180 <= lon <= 180:
            return "longitude (first value) must be in [-180, 180]"
    return None


class Snapper:
    """Nearest-node queries on one graph's positions (built once per graph)."""

    def __init__(self, graph: Graph, geographic: bool, source: str | None = None) -> None:
        if graph.positions is None:
            raise InputError("the graph has no node positions, so points cannot be snapped "
                             "to nodes: give node ids", source=source, field="pos")
        if graph.n == 0:
            raise InputError("the graph has no nodes to snap to", source=source,
                             field="nodes")
        self.graph = graph
        self.geographic = bool(geographic)
        positions = np.asarray(graph.positions, dtype=np.float64)
        if self.geographic and not lonlat_in_range(positions):
            k = int(np.flatnonzero((np.abs(positions[:, 0]) > 180)
                                   | (np.abs(positions[:, 1]) > 90))[0])
            raise InputError(f"the graph's positions are not (lon, lat) degrees: node "
                             f"{graph.node_ids[k]!r} is at {positions[k].tolist()}",
                             field="pos", value=positions[k].tolist())
        # imported here, not with the module: scipy.spatial is a large share of a short
        # solve's start-up, and a solve whose mission gives node ids builds no snapper
        from scipy.spatial import cKDTree

        self._tree = cKDTree(_unit_vectors(positions) if self.geographic else positions)

    @property
    def unit(self) -> str:
        """``"m"`` on a lon/lat graph, else ``"graph units"``."""
        return "m" if self.geographic else "graph units"

    def snap(self, point: Any) -> Snap:
        """The node nearest ``point`` (``(x, y)``; ``(lon, lat)`` when geographic)."""
        return self.snap_many([point])[0]

    def snap_many(self, points: Any) -> list[Snap]:
        """The nearest node of each point (one vectorised tree query)."""
        if not isinstance(points, np.ndarray):
            points = list(points)
            for point in points:
                problem = point_problem(point, self.geographic)
                if problem:
                    raise InputError(problem, field="point", value=point)
        array = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        for point in array:
            problem = point_problem(point.tolist(), self.geographic)
            if problem:
                raise InputError(problem, field="point", value=point.tolist())
        if not len(array):
            return []
        query = _unit_vectors(array) if self.geographic else array
        chords, indices = self._tree.query(query)
        chords = np.atleast_1d(chords)
        indices = np.atleast_1d(indices)
        if self.geographic:
            distances = 2 * EARTH_RADIUS_M * np.arcsin(np.clip(chords / 2, 0.0, 1.0))
        else:
            distances = chords
        ids = self.graph.node_ids
        return [Snap(node=ids[int(i)], index=int(i), distance=float(d))
                for i, d in zip(indices, distances, strict=True)]


def is_point(value: Any) -> bool:
    """Whether an instance entry is meant as a point: a list (node ids never are)."""
    return isinstance(value, list | tuple)


def _entry(snap: Snap, point: Any, snapper: Snapper) -> dict[str, Any]:
    key = "distance_m" if snapper.geographic else "distance"
    return {"point": [float(c) for c in point], "node": snap.node, key: snap.distance}


def resolve_points(data: dict[str, Any], graph: Graph, snapper: Snapper | None,
                   source: str | None = None, *,
                   no_positions: str | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """Replace ``[x, y]`` points of an instance dict by the nearest node ids.

    ``start``, ``dest`` and each ``mandatory`` entry may be a node id or a point.
    Returns the dict with node ids only (other keys untouched) and a report
    ``{"start": {"point", "node", "distance_m"}, "dest": ..., "mandatory": [{"index",
    "point", "node", "distance_m"}, ...]}`` of the points snapped (``distance`` in the
    graph's units on a planar graph).  Two mandatory entries that land on one node
    are an error naming both: merging them silently would change the mission.
    ``snapper`` may be ``None`` only for a graph without positions (then any point is
    an error saying so, and ``no_positions``, the map reader's reason, when it has one).
    """
    if not isinstance(data, dict):
        raise InputError("an instance must be a JSON object", source=source)
    out = dict(data)
    report: dict[str, Any] = {}
    slots: list[tuple[str, Any]] = []
    for key in ("start", "dest"):
        if key in data and is_point(data[key]):
            slots.append((key, data[key]))
    mandatory = data.get("mandatory")
    if isinstance(mandatory, list):
        slots += [(f"mandatory[{i}]", entry) for i, entry in enumerate(mandatory)
                  if is_point(entry)]
    if not slots:
        return out, report
    if snapper is None or graph.positions is None:
        why = f" ({no_positions})" if no_positions else ""
        raise InputError(f"the graph has no node positions{why}, so points cannot be "
                         "snapped to nodes: give node ids", source=source,
                         field=slots[0][0], value=list(slots[0][1]))
    if snapper.graph is not graph and snapper.graph != graph:
        raise ValueError("the snapper was built for another graph")
    for field, point in slots:
        problem = point_problem(point, snapper.geographic)
        if problem:
            raise InputError(problem, source=source, field=field, value=list(point))
    snaps = snapper.snap_many([list(point) for _, point in slots])
    by_field = dict(zip((f for f, _ in slots), zip(snaps, (p for _, p in slots),
                                                    strict=True), strict=True))
    for key in ("start", "dest"):
        if key in by_field:
            snap, point = by_field[key]
            out[key] = snap.node
            report[key] = _entry(snap, point, snapper)
    if isinstance(mandatory, list):
        resolved: list[Any] = []
        entries: list[dict[str, Any]] = []
        owner: dict[Any, str] = {}
        for i, entry in enumerate(mandatory):
            field = f"mandatory[{i}]"
            if field in by_field:
                snap, point = by_field[field]
                node = snap.node
                text = f"point {list(point)}"
                entries.append({"index": i, **_entry(snap, point, snapper)})
            else:
                node, text = entry, f"node {entry!r}"
            if isinstance(node, int | str) and not isinstance(node, bool):
                if node in owner and (field in by_field or owner[node].startswith("point")):
                    raise InputError(f"{owner[node]} and {text} both snap to node {node!r}; "
                                     "give distinct points or the node id once",
                                     source=source, field=field, value=node)
                owner.setdefault(node, text)
            resolved.append(node)
        out["mandatory"] = resolved
        if entries:
            report["mandatory"] = entries
    return out, report
