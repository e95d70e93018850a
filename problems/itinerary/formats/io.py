"""Reading and writing instances and missions (the first step of a solve, thesis §3.1).

An instance file is ``{"start": id, "dest": id, "mandatory": [ids]}`` (plus an
optional ``"name"``) for a graph given separately; a mission file is one object that
also holds the graph: ``{"graph": <node-link>, "start", "dest", "mandatory"}``.  Both
may carry route constraints (thesis §7.2, future work 1): ``"excluded_nodes"``,
``"excluded_edges"`` (``[u, v]`` pairs), ``"max_crossings"`` (every edge) and
``"edge_max_crossings"`` (``[u, v, limit]`` triples); see
:mod:`maneuver.problems.itinerary.constraints`.  ``"excluded_area"`` (a GeoJSON
polygon, :mod:`maneuver.problems.itinerary.areas`) adds the nodes and edges in it to
the exclusions, and its counts to the mission's ``origin``.
Graph files are read by :mod:`maneuver.problems.itinerary.formats.graph_formats`; every
problem in a file raises :class:`~maneuver.errors.InputError` naming the file, the
field and the value.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from maneuver.errors import InputError
from maneuver.problems.itinerary.areas import AREA_KEY, area_constraints
from maneuver.problems.itinerary.constraints import (
    CONSTRAINT_KEYS,
    constraints_from_dict,
    constraints_to_dict,
)
from maneuver.problems.itinerary.formats.graph_formats import (
    graph_from_node_link,
    graph_to_node_link,
    parse_node_id,
    shorten,
    write_graph,
)
from maneuver.problems.itinerary.formats.json_files import (
    format_json,
    parse_json,
    read_json_file,
    write_text_file,
)
from maneuver.problems.itinerary.maps.loading import read_graph
from maneuver.problems.itinerary.model import Graph, Mission

INSTANCE_KEYS = ("start", "dest", "mandatory")
OPTIONAL_KEYS = ("name", *CONSTRAINT_KEYS)



# -- instances and missions ---------------------------------------------------------------

def _check_keys(data: Any, allowed: Iterable[str], required: Iterable[str],
                source: str | None, what: str) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise InputError(f"a {what} must be a JSON object", source=source, value=shorten(data))
    allowed = tuple(allowed)
    for key in data:
        if key not in allowed:
            raise InputError(f"unknown key in a {what}; known: {', '.join(allowed)}",
                             source=source, field=str(key))
    for key in required:
        if key not in data:
            raise InputError("missing field", source=source, field=key)
    return data


def instance_from_dict(data: Any, graph: Graph, source: str | None = None,
                       geographic: bool = False) -> Mission:
    """A mission on ``graph`` from ``{"start", "dest", "mandatory", "name"?}``;
    ``geographic``: the positions are lon/lat (an ``excluded_area`` is then checked
    as degrees)."""
    data = _check_keys(data, (*INSTANCE_KEYS, *OPTIONAL_KEYS), INSTANCE_KEYS, source,
                       "instance")
    return _mission(graph, data, source, geographic=geographic)


def _mission(graph: Graph, data: dict[str, Any], source: str | None,
             origin: dict[str, Any] | None = None, geographic: bool = False) -> Mission:
    for key in ("start", "dest"):
        parse_node_id(data[key], source, key)
    mandatory = data["mandatory"]
    if not isinstance(mandatory, list):
        raise InputError("must be a list of node ids", source=source, field="mandatory",
                         value=shorten(mandatory))
    for node in mandatory:
        parse_node_id(node, source, "mandatory")
    name = data.get("name")
    if name is not None and not isinstance(name, str):
        raise InputError("must be a string", source=source, field="name", value=shorten(name))
    constraints = constraints_from_dict(data, source)
    for node in constraints.excluded_nodes:
        parse_node_id(node, source, "excluded_nodes")
    for key, items in (("excluded_edges", constraints.excluded_edges),
                       ("edge_max_crossings", constraints.edge_max_crossings)):
        for item in items:
            for node in item[:2]:
                parse_node_id(node, source, key)
    if AREA_KEY in data:
        constraints, excluded = area_constraints(
            graph, data[AREA_KEY], constraints, (data["start"], data["dest"], *mandatory),
            geographic, source)
        origin = {**(origin or {}), AREA_KEY: excluded}
    return Mission.create(graph, data["start"], data["dest"], mandatory, source=source,
                          name=name, constraints=constraints, origin=origin)


def instance_to_dict(mission: Mission) -> dict[str, Any]:
    """``{"name"?, "start", "dest", "mandatory"}`` of ``mission`` (no graph)."""
    data: dict[str, Any] = {} if mission.name is None else {"name": mission.name}
    data.update(start=mission.start, dest=mission.dest, mandatory=list(mission.mandatory))
    data.update(constraints_to_dict(mission.constraints))
    return data


def read_instance(path: str | Path, graph: Graph) -> Mission:
    """Read an instance file (start, dest, mandatory) for a graph read separately."""
    path = Path(path)
    return instance_from_dict(read_json_file(path), graph, str(path))


def write_instance(mission: Mission, path: str | Path) -> None:
    """Write ``mission`` as an instance file (without its graph)."""
    path = Path(path)
    write_text_file(path, json.dumps(instance_to_dict(mission), indent=2) + "\n")


def mission_from_dict(data: Any, source: str | None = None) -> Mission:
    """A mission from ``{"graph": <node-link>, "start", "dest", "mandatory", "name"?}``.

    Unknown top-level keys are errors so that a typo (``"mandatroy"``) cannot pass
    silently.
    """
    from maneuver.problems.itinerary.maps.snapping import is_point

    data = _check_keys(data, ("graph", *INSTANCE_KEYS, *OPTIONAL_KEYS),
                       ("graph", *INSTANCE_KEYS), source, "mission")
    graph = graph_from_node_link(data["graph"], source, prefix="graph.")
    mandatory = data.get("mandatory")
    entries = [data.get("start"), data.get("dest"),
               *(mandatory if isinstance(mandatory, list) else [])]
    points = any(is_point(entry) for entry in entries)
    geographic = _geographic(data, graph, source) if points or AREA_KEY in data else False
    data, report = _snap_points(data, graph, geographic, source) if points else (data, {})
    return _mission(graph, data, source, {"snapped": report} if report else None,
                    geographic)


def _geographic(data: dict[str, Any], graph: Graph, source: str | None) -> bool:
    """Whether a self-contained mission's graph is lon/lat: its ``"graph"`` metadata
    says ``"geographic": true`` (checked to hold degrees), as for a separate graph
    file."""
    from maneuver.problems.itinerary.maps.loading import META_GEOGRAPHIC, check_geographic

    meta = data["graph"].get("graph") if isinstance(data["graph"], dict) else None
    geographic = (isinstance(meta, dict) and meta.get(META_GEOGRAPHIC) is True
                  and graph.positions is not None)
    if geographic:
        check_geographic(graph, source, prefix="graph.")
    return geographic


def _snap_points(data: dict[str, Any], graph: Graph, geographic: bool,
                 source: str | None) -> tuple[dict[str, Any], dict[str, Any]]:
    """``[x, y]`` points of a self-contained mission snapped to their nearest nodes, as
    for a mission on a separate graph file (:mod:`..map_missions`): the graph is the
    same node-link object either way."""
    from maneuver.problems.itinerary.maps.snapping import Snapper, resolve_points

    snapper = Snapper(graph, geographic, source) if graph.positions is not None else None
    return resolve_points(data, graph, snapper, source)


def mission_to_dict(mission: Mission) -> dict[str, Any]:
    """The mission-file object of ``mission`` (graph included)."""
    data: dict[str, Any] = {} if mission.name is None else {"name": mission.name}
    data["graph"] = graph_to_node_link(mission.graph)
    data.update(start=mission.start, dest=mission.dest, mandatory=list(mission.mandatory))
    data.update(constraints_to_dict(mission.constraints))
    return data


def read_mission(path: str | Path) -> Mission:
    """Read a self-contained mission file."""
    path = Path(path)
    return mission_from_dict(read_json_file(path), str(path))


def write_mission(mission: Mission, path: str | Path) -> None:
    """Write ``mission`` as a self-contained mission file."""
    write_text_file(Path(path), format_json(mission_to_dict(mission)))


__all__ = [
    "format_json",
    "graph_from_node_link",
    "graph_to_node_link",
    "instance_from_dict",
    "instance_to_dict",
    "mission_from_dict",
    "mission_to_dict",
    "parse_json",
    "read_graph",
    "read_instance",
    "read_mission",
    "write_graph",
    "write_instance",
    "write_mission",
]
