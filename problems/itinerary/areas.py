"""Excluded areas: a GeoJSON polygon that forbids every node and track inside it.

Thesis §7.2, future work 1: an operator forbids a zone (a flooded district, a
checkpoint's surroundings).  Listing its nodes and edges by hand is error-prone on a
real map, so a mission may give the zone itself as ``excluded_area``: a GeoJSON
``Polygon`` or ``MultiPolygon`` (also wrapped as a ``Feature`` or a
``FeatureCollection`` of such features) in the graph's coordinates (``[lon, lat]``
on a geographic map, the node ``pos`` units otherwise).  The area resolves to
ordinary exclusions before the mission is built (:func:`area_constraints`), so
:class:`~maneuver.problems.itinerary.constraints.RouteConstraints` and every solver
are unchanged and stay exact:

- a node strictly inside the area or on its boundary is excluded (a hole is outside;
  a hole's boundary is the area's boundary, so it counts as inside);
- an edge whose two ends lie outside the area is excluded when its straight segment
  enters the area's interior (crossing a corner, or passing between two boundary
  points through the inside, both ends outside); a segment that only touches the
  boundary, runs along it, or lies in a hole is kept.  The edges at an excluded node
  go with the node.

The test is planar: lon/lat are treated as x/y, which is exact enough for zones of a
few km (a straight road is then a straight segment in degrees as well as on the
ground, to well under a metre).  The antimeridian is not supported: a polygon that
spans more than 180 degrees of longitude is refused rather than guessed.  Points
within ``1e-9`` of the area's size from a ring count as on the boundary, so that
rounding in the input cannot flip a node on the boundary to the outside.

Both tests are vectorised, so that a city map is resolved while the mission is read:
the ring edges are looped over (a few hundred), the nodes and graph edges are
arrays sorted by ``y``, and each ring edge only looks at the band of ``y`` it spans
(100k nodes and 500k edges under a 300-vertex polygon: about 0.2 s).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary.constraints import RouteConstraints

#: The mission key of an excluded area.
AREA_KEY = "excluded_area"

#: :func:`classify_points` classes.
OUTSIDE, BOUNDARY, INTERIOR = 0, 1, 2

#: The boundary's thickness, relative to the area's size (module docstring).
RELATIVE_TOLERANCE = 1e-9

GEOMETRY_TYPES = ("Polygon", "MultiPolygon")


@dataclass(frozen=True, eq=False)
class Area:
    """Polygons (each a tuple of closed rings, ``k x 2`` arrays, the first the outer
    ring and the others its holes) whose union is the area."""

    polygons: tuple[tuple[np.ndarray, ...], ...]

    @cached_property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of every ring."""
        stacked = np.concatenate([ring for polygon in self.polygons for ring in polygon])
        low, high = stacked.min(axis=0), stacked.max(axis=0)
        return float(low[0]), float(low[1]), float(high[0]), float(high[1])

    @cached_property
    def tolerance(self) -> float:
        """How close to a ring a point counts as on it (module docstring)."""
        xmin, ymin, xmax, ymax = self.bounds
        size = max(xmax - xmin, ymax - ymin)
        scale = max(abs(xmin), abs(xmax), abs(ymin), abs(ymax))
        return max(RELATIVE_TOLERANCE * size, 4 * sys.float_info.epsilon * scale,
                   sys.float_info.min)

    def ring_edges(self) -> Iterable[tuple[float, float, float, float]]:
        """Every ring edge ``(x1, y1, x2, y2)`` of every polygon."""
        for polygon in self.polygons:
            for ring in polygon:
                yield from (tuple(row) for row in np.hstack([ring[:-1], ring[1:]]).tolist())


# -- reading the GeoJSON ------------------------------------------------------------------

def parse_area(value: Any, source: str | None, geographic: bool) -> Area:
    """The :class:`Area` of a mission's ``excluded_area``; every problem is an
    InputError naming the exact field (``excluded_area.coordinates[0][2]``) and the
    value, never a repaired polygon."""
    polygons: list[tuple[np.ndarray, ...]] = []
    reader = _Reader(source, geographic, polygons)
    if isinstance(value, dict) and value.get("type") == "FeatureCollection":
        features = value.get("features")
        if not isinstance(features, list) or not features:
            raise InputError("a FeatureCollection needs a non-empty list of features",
                             source=source, field=f"{AREA_KEY}.features",
                             value=type(features).__name__)
        for i, feature in enumerate(features):
            reader.feature(feature, f"{AREA_KEY}.features[{i}]")
    elif isinstance(value, dict) and value.get("type") == "Feature":
        reader.feature(value, AREA_KEY)
    else:
        reader.geometry(value, AREA_KEY)
    return Area(tuple(polygons))


@dataclass
class _Reader:
    """Walks the GeoJSON object, appending each polygon's rings to ``polygons``."""

    source: str | None
    geographic: bool
    polygons: list[tuple[np.ndarray, ...]]

    def fail(self, message: str, field: str, value: Any = None) -> InputError:
        return InputError(message, source=self.source, field=field, value=value)

    def feature(self, value: Any, field: str) -> None:
        if not isinstance(value, dict) or value.get("type") != "Feature":
            raise self.fail("expected a GeoJSON Feature", field,
                            value.get("type") if isinstance(value, dict)
                            else type(value).__name__)
        self.geometry(value.get("geometry"), f"{field}.geometry")

    def geometry(self, value: Any, field: str) -> None:
        if not isinstance(value, dict):
            raise self.fail("expected a GeoJSON Polygon or MultiPolygon (or a Feature or "
                            "FeatureCollection of them)", field,
                            "null" if value is None else type(value).__name__)
        kind = value.get("type")
        if kind not in GEOMETRY_TYPES:
            raise self.fail("expected a GeoJSON Polygon or MultiPolygon (or a Feature or "
                            "FeatureCollection of them)", f"{field}.type",
                            "null" if kind is None else kind)
        coordinates = value.get("coordinates")
        field = f"{field}.coordinates"
        if kind == "Polygon":
            self.polygon(coordinates, field)
            return
        if not isinstance(coordinates, list | tuple) or not coordinates:
            raise self.fail("a MultiPolygon needs a non-empty list of polygons", field,
                            _shown(coordinates))
        for p, polygon in enumerate(coordinates):
            self.polygon(polygon, f"{field}[{p}]")

    def polygon(self, rings: Any, field: str) -> None:
        if not isinstance(rings, list | tuple) or not rings:
            raise self.fail("a polygon is a non-empty list of rings (the outer ring, then "
                            "its holes)", field, _shown(rings))
        arrays = tuple(self.ring(ring, f"{field}[{r}]") for r, ring in enumerate(rings))
        if self.geographic:
            lon = np.concatenate([ring[:, 0] for ring in arrays])
            span = float(lon.max() - lon.min())
            if span > 180:
                raise self.fail("a polygon spanning more than 180 degrees of longitude "
                                "(across the antimeridian, or around the globe) is not "
                                "supported", field, round(span, 6))
        self.polygons.append(arrays)

    def ring(self, ring: Any, field: str) -> np.ndarray:
        if not isinstance(ring, list | tuple) or len(ring) < 4:
            raise self.fail("a ring is a list of at least 4 positions, the last equal to "
                            "the first", field, _shown(ring))
        points = [self.position(item, f"{field}[{k}]") for k, item in enumerate(ring)]
        if points[0] != points[-1]:
            raise self.fail(f"a ring must end where it starts ({list(points[0])}): "
                            "GeoJSON rings are closed", f"{field}[{len(ring) - 1}]",
                            ring[-1])
        return np.array(points, dtype=np.float64)

    def position(self, item: Any, field: str) -> tuple[float, float]:
        pair = "[lon, lat]" if self.geographic else "[x, y]"
        if not isinstance(item, list | tuple) or len(item) not in (2, 3):
            raise self.fail(f"a position is a {pair} pair of numbers (a third, the "
                            "altitude, is ignored)", field, _shown(item))
        for number in item:
            if isinstance(number, bool) or not isinstance(number, int | float):
                raise self.fail(f"a position is a {pair} pair of numbers", field, item)
            if (isinstance(number, int) and abs(number) > sys.float_info.max) or (
                    isinstance(number, float) and not math.isfinite(number)):
                raise self.fail("a position's coordinates must be finite numbers", field,
                                item)
        x, y = float(item[0]), float(item[1])
        if self.geographic and (abs(x) > 180 or abs(y) > 90):
            raise self.fail("the map is lon/lat: a longitude is in [-180, 180] and a "
                            "latitude in [-90, 90]", field, item)
        return x, y


def _shown(value: Any) -> Any:
    """``value`` as an InputError shows it (``None`` would show nothing)."""
    return "null" if value is None else value


# -- geometry -----------------------------------------------------------------------------

def classify_points(points: np.ndarray, area: Area) -> np.ndarray:
    """:data:`OUTSIDE`, :data:`BOUNDARY` or :data:`INTERIOR` for each of the ``n x 2``
    ``points`` (int8): even-odd ray casting over a polygon's rings (so a hole is
    outside), within :attr:`Area.tolerance` of a ring on the boundary, the union over
    the polygons (interior of one wins over the boundary of another)."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    classes = np.zeros(len(points), dtype=np.int8)
    eps = area.tolerance
    for polygon in area.polygons:
        stacked = np.concatenate(polygon)
        low, high = stacked.min(axis=0) - eps, stacked.max(axis=0) + eps
        near = np.flatnonzero(np.all((points >= low) & (points <= high), axis=1))
        if not near.size:
            continue
        order = near[np.argsort(points[near, 1], kind="stable")]
        px, py = points[order, 0], points[order, 1]
        odd = np.zeros(order.size, dtype=bool)
        edge = np.zeros(order.size, dtype=bool)
        for ring in polygon:
            for x1, y1, x2, y2 in np.hstack([ring[:-1], ring[1:]]).tolist():
                _ray_and_boundary(px, py, (x1, y1, x2, y2), eps, odd, edge)
        found = np.where(edge, BOUNDARY, np.where(odd, INTERIOR, OUTSIDE)).astype(np.int8)
        classes[order] = np.maximum(classes[order], found)
    return classes


def _ray_and_boundary(px: np.ndarray, py: np.ndarray, segment: tuple[float, ...],
                      eps: float, odd: np.ndarray, edge: np.ndarray) -> None:
    """One ring edge's share of :func:`classify_points` on points sorted by ``y``:
    toggles ``odd`` where the ray towards +x crosses it, sets ``edge`` within ``eps``."""
    x1, y1, x2, y2 = segment
    low, high = min(y1, y2), max(y1, y2)
    if y1 != y2:  # the points with low <= y < high: the half-open rule counts a vertex once
        lo, hi = np.searchsorted(py, (low, high), side="left")
        if hi > lo:
            xs = x1 + (py[lo:hi] - y1) * ((x2 - x1) / (y2 - y1))
            odd[lo:hi] ^= px[lo:hi] < xs
    lo = int(np.searchsorted(py, low - eps, side="left"))
    hi = int(np.searchsorted(py, high + eps, side="right"))
    if hi <= lo:
        return
    band = slice(lo, hi)
    dx, dy = x2 - x1, y2 - y1
    ux, uy = px[band] - x1, py[band] - y1
    length2 = dx * dx + dy * dy
    t = np.clip((ux * dx + uy * dy) / length2, 0.0, 1.0) if length2 > 0 else 0.0
    edge[band] |= (ux - t * dx) ** 2 + (uy - t * dy) ** 2 <= eps * eps


def segments_entering(points: np.ndarray, tails: np.ndarray, heads: np.ndarray,
                      area: Area, classes: np.ndarray | None = None) -> np.ndarray:
    """For each segment ``points[tails[k]] -> points[heads[k]]``, whether it enters the
    area's interior (module docstring).  ``classes``: :func:`classify_points` of
    ``points`` when the caller has it.

    Exact up to :attr:`Area.tolerance`: the segment is cut at every point where it
    meets a ring (a proper crossing, or a ring vertex on it, which covers corners and
    collinear overlaps); between two cuts it does not meet the boundary, so the
    middle of each piece says whether that piece is inside.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    tails, heads = np.asarray(tails, dtype=np.int64), np.asarray(heads, dtype=np.int64)
    if classes is None:
        classes = classify_points(points, area)
    tail_class, head_class = classes[tails], classes[heads]
    result = (tail_class == INTERIOR) | (head_class == INTERIOR)
    eps = area.tolerance
    xmin, ymin, xmax, ymax = area.bounds
    x, y = np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1])
    px, py, qx, qy = x[tails], y[tails], x[heads], y[heads]
    candidate = ~result
    candidate &= (np.maximum(px, qx) >= xmin - eps) & (np.minimum(px, qx) <= xmax + eps)
    candidate &= (np.maximum(py, qy) >= ymin - eps) & (np.minimum(py, qy) <= ymax + eps)
    candidate &= (np.abs(qx - px) > eps) | (np.abs(qy - py) > eps)  # a point: its class
    chosen = np.flatnonzero(candidate)
    if not chosen.size:
        return result
    p = np.column_stack([px[chosen], py[chosen]])
    q = np.column_stack([qx[chosen], qy[chosen]])
    cut, t = _cuts(p, q, area, eps)
    # a segment that no ring cuts and whose ends are both outside stays outside
    check = (tail_class[chosen] == BOUNDARY) | (head_class[chosen] == BOUNDARY)
    check[cut] = True
    position = np.cumsum(check) - 1
    kept = np.flatnonzero(check)
    result[chosen[kept]] = _any_piece_inside(p[kept], q[kept], (position[cut], t), area)
    return result


def _cuts(p: np.ndarray, q: np.ndarray, area: Area,
          eps: float) -> tuple[np.ndarray, np.ndarray]:
    """``(segment, t)`` of every point in the open segments ``p -> q`` where a ring
    crosses or touches them (:func:`segments_entering`)."""
    low, high = np.minimum(p, q), np.maximum(p, q)
    extent = high[:, 1] - low[:, 1]
    short = extent <= float(np.quantile(extent, 0.95))  # sorted by y: banded look-ups
    groups = []
    for members in (np.flatnonzero(short), np.flatnonzero(~short)):
        if members.size:
            members = members[np.argsort(low[members, 1], kind="stable")]
            groups.append((members, low[members, 1], float(extent[members].max())))
    found_segments, found_t = [], []
    d = q - p
    length2 = np.einsum("ij,ij->i", d, d)
    for x1, y1, x2, y2 in area.ring_edges():
        for members, ys, reach in groups:
            lo = int(np.searchsorted(ys, min(y1, y2) - eps - reach, side="left"))
            hi = int(np.searchsorted(ys, max(y1, y2) + eps, side="right"))
            band = members[lo:hi]
            band = band[(high[band, 1] >= min(y1, y2) - eps)
                        & (low[band, 0] <= max(x1, x2) + eps)
                        & (high[band, 0] >= min(x1, x2) - eps)]
            if not band.size:
                continue
            segment, t = _ring_edge_cuts(p[band], d[band], length2[band],
                                         (x1, y1, x2, y2), eps)
            found_segments.append(band[segment])
            found_t.append(t)
    if not found_segments:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    return np.concatenate(found_segments), np.concatenate(found_t)


def _ring_edge_cuts(p: np.ndarray, d: np.ndarray, length2: np.ndarray,
                    ring_edge: tuple[float, float, float, float],
                    eps: float) -> tuple[np.ndarray, np.ndarray]:
    """Where one ring edge ``a -> b`` cuts the segments ``p -> p + d``: a proper
    crossing (each strictly on both sides of the other's line), or ``a`` on the open
    segment (``b`` is the next edge's ``a``); ``(segment positions, t)``."""
    ax, ay, bx, by = ring_edge
    ex, ey = bx - ax, by - ay
    ring_length = math.hypot(ex, ey)
    length = np.sqrt(length2)
    # sides of the segment's ends against the ring edge's line, and of a, b against
    # the segment's line (cross products: a length times a signed distance)
    side_p = ex * (p[:, 1] - ay) - ey * (p[:, 0] - ax)
    side_q = side_p + ex * d[:, 1] - ey * d[:, 0]
    side_a = d[:, 0] * (ay - p[:, 1]) - d[:, 1] * (ax - p[:, 0])
    side_b = d[:, 0] * (by - p[:, 1]) - d[:, 1] * (bx - p[:, 0])
    far = eps * ring_length
    proper = (((side_p > far) & (side_q < -far)) | ((side_p < -far) & (side_q > far))) & (
        ((side_a > eps * length) & (side_b < -eps * length))
        | ((side_a < -eps * length) & (side_b > eps * length)))
    t_proper = side_p / np.where(proper, side_p - side_q, 1.0)
    t_vertex = (d[:, 0] * (ax - p[:, 0]) + d[:, 1] * (ay - p[:, 1])) / length2
    margin = eps / length
    vertex = (np.abs(side_a) <= eps * length) & (t_vertex > margin) & (t_vertex < 1 - margin)
    segments = np.concatenate([np.flatnonzero(proper), np.flatnonzero(vertex)])
    return segments, np.concatenate([t_proper[proper], t_vertex[vertex]])


def _any_piece_inside(p: np.ndarray, q: np.ndarray, cuts: tuple[np.ndarray, np.ndarray],
                      area: Area) -> np.ndarray:
    """Whether the middle of any piece of each segment between its cuts (and its ends)
    is in the area's interior."""
    count = len(p)
    segments = np.concatenate([np.arange(count), np.arange(count), cuts[0]])
    t = np.concatenate([np.zeros(count), np.ones(count), cuts[1]])
    order = np.lexsort((t, segments))
    segments, t = segments[order], t[order]
    same = segments[1:] == segments[:-1]  # consecutive cuts of one segment bound a piece
    owner = segments[:-1][same]
    middle_t = ((t[:-1] + t[1:]) / 2)[same]
    middles = p[owner] + middle_t[:, None] * (q[owner] - p[owner])
    inside = classify_points(middles, area) == INTERIOR
    return np.bincount(owner[inside], minlength=count) > 0


# -- a mission's area as exclusions -------------------------------------------------------

def area_constraints(graph: Any, value: Any, constraints: RouteConstraints,
                     terminals: Iterable[Any], geographic: bool,
                     source: str | None) -> tuple[RouteConstraints, dict[str, int]]:
    """``constraints`` with the nodes and edges that the ``excluded_area`` ``value``
    excludes (module docstring) merged in, each once, and the counts for the
    mission's ``origin``: ``{"nodes": in the area, "edges": crossing it with both
    ends outside}``.  A terminal in the area, a graph without positions and an edge
    in the area with a crossing limit are InputErrors."""
    if graph.positions is None:
        raise InputError("excluded_area needs node positions: the graph has none",
                         source=source, field=AREA_KEY)
    area = parse_area(value, source, geographic)
    classes = classify_points(graph.positions, area)
    inside = classes != OUTSIDE
    for node in terminals:
        if _known(graph, node) and inside[graph.index[node]]:
            raise InputError("the node lies in the area; the start, the destination and "
                             "the mandatory nodes cannot be excluded", source=source,
                             field=AREA_KEY, value=node)
    tails, heads = graph.edge_tails, graph.edge_heads
    outer = np.flatnonzero(~inside[tails] & ~inside[heads])
    crossing = outer[segments_entering(graph.positions, tails[outer], heads[outer], area,
                                       classes)]

    def key(u: int, v: int) -> tuple[int, int]:
        return (u, v) if graph.directed else (min(u, v), max(u, v))

    crossed = {key(u, v) for u, v in zip(tails[crossing].tolist(), heads[crossing].tolist(),
                                         strict=True)}
    for item in constraints.edge_max_crossings:
        u, v = item[0], item[1]
        if _known(graph, u) and _known(graph, v):
            iu, iv = graph.index[u], graph.index[v]
            if inside[iu] or inside[iv] or key(iu, iv) in crossed:
                raise InputError(f"edge {u!r}-{v!r} lies in excluded_area and has a "
                                 "crossing limit", source=source, field="edge_max_crossings",
                                 value=list(item))
    ids = graph.node_ids
    known = {graph.index[v] for v in constraints.excluded_nodes if _known(graph, v)}
    nodes = [ids[i] for i in np.flatnonzero(inside).tolist() if i not in known]
    given = {key(graph.index[u], graph.index[v]) for u, v in constraints.excluded_edges
             if _known(graph, u) and _known(graph, v)}
    edges = [(ids[u], ids[v]) for u, v in zip(tails[crossing].tolist(),
                                              heads[crossing].tolist(), strict=True)
             if key(u, v) not in given]
    merged = RouteConstraints((*constraints.excluded_nodes, *nodes),
                              (*constraints.excluded_edges, *edges),
                              constraints.max_crossings, constraints.edge_max_crossings)
    return merged, {"nodes": int(inside.sum()), "edges": int(crossing.size)}


def _known(graph: Any, node: Any) -> bool:
    """Whether ``node`` is a node id of ``graph`` (other values are left for the
    mission's own checks to name)."""
    return not isinstance(node, bool) and isinstance(node, int | str) and node in graph
