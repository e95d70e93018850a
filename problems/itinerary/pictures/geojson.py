"""The itinerary as GeoJSON (RFC 7946), for any map viewer: ``maneuver solve ...
--geojson FILE`` and ``maneuver plot ... --geojson FILE`` (docs/pictures.md).

A ``FeatureCollection`` of, first, the itinerary: a ``LineString`` through the node
positions of the path (``[x, y]`` read as ``[longitude, latitude]``, the order RFC 7946
§3.1.1 fixes; the graphs OSMnx writes store ``x`` = longitude and ``y`` = latitude),
with ``node_ids`` (the path), ``cumulative_cost`` (per vertex, ``0`` first, summed from
the graph's own arc weights), ``cost``, ``status`` and ``order`` (the mandatory nodes by
first visit, thesis §3.3.4) as properties.  A path of one node (start = destination, no
mandatory node) cannot be a LineString, which needs two positions (§3.1.4): it is a
``Point`` with the same properties.  A result without a path (infeasible, unknown) has
no itinerary feature.  Then one ``Point`` per terminal: ``role`` (``start``,
``destination``, ``mandatory``), ``node_id`` and ``visit`` (``0`` for the start, the
first-visit rank ``1..k`` of a mandatory node, ``k + 1`` for the destination;
``null`` for a mandatory node of a result without a path), the mandatory nodes in
visiting order.  Then the route constraints (thesis §7.2), if any: one ``Point`` per
excluded node (``role`` ``excluded``) and one ``LineString`` per excluded edge
(``role`` ``excluded_edge``, ``node_ids`` its two ends), so that a viewer shows where
the vehicle may not go.

On a terrain map (nodes with an ``elevation``), every position of the itinerary is
``[longitude, latitude, elevation]`` (RFC 7946 §3.1.1 allows the height as a third
element), and the itinerary's properties add the walk's ``gain`` and ``loss``
(metres, in the walk's direction) and ``max_slope`` (degrees, its steepest edge): the
two facts the thesis' planner reads per edge are distance and maximum slope (§5.2.1).
A node without a height keeps two coordinates.

A graph without positions is refused: GeoJSON is coordinates, and a made-up layout
would put the itinerary somewhere on Earth it is not.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from maneuver.errors import InputError
from maneuver.problems.itinerary.formats.json_files import write_text_file
from maneuver.problems.itinerary.pictures.plot import as_mission
from maneuver.problems.itinerary.pictures.walk import Walk, result_cost, result_walk
from maneuver.result import Result


def _position(positions: Any, index: int) -> list[float]:
    x, y = positions[index]
    return [float(x), float(y)]


def _number(value: Any) -> float | None:
    """A JSON-safe number: non-finite ones (an infeasible cost) become ``null``."""
    if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
        return float(value)
    return None


def _itinerary_feature(mission: Any, result: Result, walk: Walk,
                       terrain: Any = None) -> dict[str, Any]:
    graph = mission.graph
    ids = graph.node_ids
    coordinates = [_position(graph.positions, i) for i in walk.path]
    along = None
    if terrain is not None:
        from maneuver.problems.itinerary.pictures.terrain import walk_terrain

        along = walk_terrain(graph, walk, terrain)
    if along is not None:
        for position, height in zip(coordinates, along.elevation.tolist(), strict=True):
            if math.isfinite(height):
                position.append(round(height, 3))
    geometry = ({"type": "LineString", "coordinates": coordinates} if len(coordinates) >= 2
                else {"type": "Point", "coordinates": coordinates[0]})
    properties: dict[str, Any] = {
        "role": "itinerary",
        "node_ids": [ids[i] for i in walk.path],
        "cumulative_cost": walk.cumulative_costs,
        "cost": _number(result_cost(result, walk)),
        "status": str(result.status),
        "order": list(walk.order),
    }
    if along is not None:
        properties.update(along.summary())
    if mission.name:
        properties["name"] = mission.name
    if result.objectives:
        properties["objectives"] = {k: _number(v) for k, v in result.objectives.items()}
    return {"type": "Feature", "geometry": geometry, "properties": properties}


def _terminal(mission: Any, index: int, role: str, visit: int | None) -> dict[str, Any]:
    graph = mission.graph
    return {"type": "Feature",
            "geometry": {"type": "Point", "coordinates": _position(graph.positions, index)},
            "properties": {"role": role, "node_id": graph.node_ids[index], "visit": visit}}


def itinerary_geojson(mission: Any, result: Result, *, source: str | None = None,
                      terrain: Any = None) -> dict[str, Any]:
    """The GeoJSON ``FeatureCollection`` of ``result`` on ``mission`` (module docstring).

    ``mission`` is an itinerary mission or an instance wrapping one as ``.mission``;
    ``source`` names the result's file in errors; ``terrain`` (a
    :class:`~.terrain.MapTerrain`) gives the heights and slopes of a terrain map.  A
    graph without positions, or a path that is not a walk of the graph, is an
    :class:`InputError`.
    """
    mission = as_mission(mission)
    graph = mission.graph
    if graph.positions is None:
        raise InputError("the graph has no node positions and GeoJSON needs coordinates "
                         "(give a graph file with x/y or pos per node)", source=source,
                         field="positions")
    walk = result_walk(mission, result, source=source)
    features: list[dict[str, Any]] = []
    if walk is not None:
        features.append(_itinerary_feature(mission, result, walk, terrain))
    index = graph.index
    rank = {} if walk is None else {index[node]: i for i, node in
                                    enumerate(walk.order, start=1)}
    k = len(mission.mandatory_indices)
    features.append(_terminal(mission, mission.start_index, "start", 0))
    by_visit = sorted(mission.mandatory_indices.tolist(),
                      key=lambda node: rank.get(node, k + 1))  # stable: unvisited last
    for node in by_visit:
        features.append(_terminal(mission, node, "mandatory", rank.get(node)))
    features.append(_terminal(mission, mission.dest_index, "destination", k + 1))
    features.extend(_exclusions(mission))
    return {"type": "FeatureCollection", "features": features}


def _exclusions(mission: Any) -> list[dict[str, Any]]:
    """Excluded nodes as Points, excluded edges as two-position LineStrings."""
    constraints = mission.constraints
    graph = mission.graph
    positions = graph.positions
    index = graph.index
    features = [{"type": "Feature",
                 "geometry": {"type": "Point",
                              "coordinates": _position(positions, index[node])},
                 "properties": {"role": "excluded", "node_id": node}}
                for node in constraints.excluded_nodes]
    features += [{"type": "Feature",
                  "geometry": {"type": "LineString",
                               "coordinates": [_position(positions, index[u]),
                                               _position(positions, index[v])]},
                  "properties": {"role": "excluded_edge", "node_ids": [u, v]}}
                 for u, v in constraints.excluded_edges]
    return features


def write_geojson(mission: Any, result: Result, path: str | Path, *,
                  source: str | None = None, terrain: Any = None) -> None:
    """Write :func:`itinerary_geojson` to ``path`` (UTF-8 JSON, strict: no NaN)."""
    data = itinerary_geojson(mission, result, source=source, terrain=terrain)
    write_text_file(Path(path), json.dumps(data, indent=1, allow_nan=False) + "\n")
