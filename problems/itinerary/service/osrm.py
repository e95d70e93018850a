"""OSRM's ``trip`` service shape: the query users already know, our proven optima.

``GET /trip/v1/{profile}/{lon,lat;lon,lat;...}?source=first&destination=last&
roundtrip=false``: the first coordinate is the start, the last the destination, the
others the mandatory points.  OSRM solves it by brute force up to 10 points and by
farthest insertion above (a heuristic); the answer here is the stack's (the default
stack's is a proven optimum, status ``optimal``).  Only the fixed-ends, one-way trip
is supported: other values of ``source``, ``destination`` or ``roundtrip`` are a 400
saying so.  ``geometries`` may be ``polyline`` (OSRM's default, precision 5),
``polyline6`` or ``geojson``; ``overview=false`` leaves the geometry out.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from maneuver.problems.itinerary.maps.snapping import EARTH_RADIUS_M
from maneuver.problems.itinerary.service.errors import RequestError
from maneuver.problems.itinerary.service.graphs import ServedGraph

SUPPORTED = {"source": "first", "destination": "last", "roundtrip": "false"}
GEOMETRIES = ("polyline", "polyline6", "geojson")
OVERVIEWS = ("simplified", "full", "false")
IGNORED_FALSE = ("steps", "annotations")


def parse_coordinates(text: str) -> list[list[float]]:
    """``"lon,lat;lon,lat"`` as pairs; at least two (start and destination)."""
    points = []
    for i, part in enumerate(text.split(";")):
        pieces = part.split(",")
        try:
            point = [float(p) for p in pieces]
        except ValueError:
            point = []
        if len(point) != 2 or not all(math.isfinite(v) for v in point):
            raise RequestError(400, "coordinates must be 'lon,lat;lon,lat;...' (finite "
                                    "numbers)", f"coordinates[{i}]", part)
        points.append(point)
    if len(points) < 2:
        raise RequestError(400, "need at least two coordinates (the first is the start, "
                                "the last the destination)", "coordinates", text)
    return points


def check_options(query: Mapping[str, str]) -> dict[str, str]:
    """The options this service honours; a 400 for the ones it does not."""
    for key, wanted in SUPPORTED.items():
        value = query.get(key, wanted)
        if value != wanted:
            raise RequestError(400, "only source=first&destination=last&roundtrip=false is "
                                    "supported (the start, destination and mandatory points "
                                    "of a mission)", key, value, osrm_code="NotImplemented")
    geometries = query.get("geometries", "polyline")
    if geometries not in GEOMETRIES:
        raise RequestError(400, f"geometries must be one of {', '.join(GEOMETRIES)}",
                           "geometries", geometries, osrm_code="InvalidOptions")
    overview = query.get("overview", "simplified")
    if overview not in OVERVIEWS:
        raise RequestError(400, f"overview must be one of {', '.join(OVERVIEWS)} (the full "
                                "path is always returned)", "overview", overview,
                           osrm_code="InvalidOptions")
    for key in IGNORED_FALSE:
        if query.get(key, "false") != "false":
            raise RequestError(400, f"{key} are not provided", key, query[key],
                               osrm_code="NotImplemented")
    return {"geometries": geometries, "overview": overview}


def encode_polyline(points: Sequence[Sequence[float]], precision: int = 5) -> str:
    """Google's encoded polyline of ``(lon, lat)`` points, written lat first as OSRM
    does."""
    factor = 10 ** precision
    out: list[str] = []
    last_lat = last_lon = 0
    for lon, lat in points:
        lat_i, lon_i = round(lat * factor), round(lon * factor)
        for delta in (lat_i - last_lat, lon_i - last_lon):
            value = ~(delta << 1) if delta < 0 else delta << 1
            while value >= 0x20:
                out.append(chr((0x20 | (value & 0x1F)) + 63))
                value >>= 5
            out.append(chr(value + 63))
        last_lat, last_lon = lat_i, lon_i
    return "".join(out)


def _segment_lengths(xy: np.ndarray, geographic: bool) -> np.ndarray:
    """Length of each step of a path of positions (metres on a map)."""
    if len(xy) < 2:
        return np.zeros(0)
    if not geographic:
        return np.hypot(*np.diff(xy, axis=0).T)
    lon, lat = np.radians(xy[:, 0]), np.radians(xy[:, 1])
    a = (np.sin(np.diff(lat) / 2) ** 2
         + np.cos(lat[:-1]) * np.cos(lat[1:]) * np.sin(np.diff(lon) / 2) ** 2)
    return 2 * EARTH_RADIUS_M * np.arcsin(np.sqrt(np.minimum(a, 1.0)))


def _step_weights(served: ServedGraph, path: Sequence[int]) -> list[float]:
    """The weight of each arc of an index path (the cheapest parallel arc)."""
    graph = served.graph
    indptr, heads, weights = graph.out_indptr, graph.out_indices, graph.out_weights
    steps = []
    for a, b in itertools.pairwise(path):
        lo, hi = indptr[a], indptr[a + 1]
        hits = np.flatnonzero(heads[lo:hi] == b)
        steps.append(float(weights[lo + hits[0]]) if hits.size else 0.0)
    return steps


def trip_response(served: ServedGraph, answer: dict[str, Any], terminals: list[Any],
                  snaps: list[dict[str, Any]], options: dict[str, str]) -> dict[str, Any]:
    """OSRM's trip answer for a solved mission.

    ``terminals`` are the node ids of the input coordinates in input order (first =
    start, last = destination) and ``snaps`` their snapping report entries.
    """
    graph = served.graph
    solution = answer["solution"]
    path = [graph.index[node] for node in solution["path"]]
    visit = [terminals[0], *solution["order"], terminals[-1]]
    # where each leg ends on the path: the first visit of each terminal in trip order
    cuts = [0]
    for node in visit[1:-1]:
        cuts.append(next(i for i in range(cuts[-1], len(path)) if path[i] == graph.index[node]))
    cuts.append(len(path) - 1)
    steps = _step_weights(served, path)
    xy = None if graph.positions is None else graph.positions[path]
    lengths = (np.asarray(steps) if served.weight == "length" or xy is None
               else _segment_lengths(xy, served.geographic))
    is_time = served.weight == "travel_time"
    legs = []
    for a, b in itertools.pairwise(cuts):
        weight = float(sum(steps[a:b]))
        legs.append({"distance": float(np.sum(lengths[a:b])),
                     "duration": weight if is_time else None,
                     "weight": weight, "summary": "", "steps": []})
    trip: dict[str, Any] = {
        "distance": float(np.sum(lengths)), "duration": answer["objective"] if is_time else None,
        "weight": answer["objective"], "weight_name": served.weight, "legs": legs,
        "status": answer["status"], "path": solution["path"],
    }
    if options["overview"] != "false" and xy is not None:
        points = [[float(x), float(y)] for x, y in xy]
        if options["geometries"] == "geojson":
            trip["geometry"] = {"type": "LineString", "coordinates": points}
        else:
            trip["geometry"] = encode_polyline(points, 6 if options["geometries"] ==
                                               "polyline6" else 5)
    position = {node: i for i, node in reversed(list(enumerate(visit)))}
    waypoints = []
    for i, (node, snap) in enumerate(zip(terminals, snaps, strict=True)):
        index = graph.index[node]
        waypoints.append({
            "waypoint_index": len(visit) - 1 if i == len(terminals) - 1 else position[node],
            "trips_index": 0,
            "location": [float(v) for v in graph.positions[index]],
            "name": str(node), "distance": snap["distance"], "hint": "",
        })
    return {"code": "Ok", "trips": [trip], "waypoints": waypoints}
