"""A request body turned into a solve job, every field checked (thesis §3.1 missions).

``{"graph", "start", "dest", "mandatory", "stack"?, "time_limit"?}``: each terminal is
a node id (an int or a string, as the graph file wrote it; never a boolean) or an
``[x, y]`` pair (``[lon, lat]`` on a map) that snaps to the nearest node.  Every
refusal names the field (``mandatory[3]``) and the value, so a client can fix it.
The job carries node ids only: a worker process holds its own copy of the graphs.
"""

from __future__ import annotations

import json
import sys
from typing import Any, NamedTuple

from maneuver.budget import TIME_LIMIT_RULE, is_time_limit
from maneuver.errors import InputError
from maneuver.json_data import no_duplicate_keys
from maneuver.problems.itinerary.areas import AREA_KEY, area_constraints
from maneuver.problems.itinerary.constraints import (
    CONSTRAINT_KEYS,
    NO_CONSTRAINTS,
    RouteConstraints,
    constraints_from_dict,
    with_no_through,
)
from maneuver.problems.itinerary.maps.snapping import point_problem
from maneuver.problems.itinerary.service.errors import RequestError
from maneuver.problems.itinerary.service.graphs import ServedGraph

KEYS = ("graph", "start", "dest", "mandatory", "stack", "time_limit", *CONSTRAINT_KEYS)



class SolveJob(NamedTuple):
    """What a worker needs to solve one mission (plain, cheap to pickle)."""

    graph: str
    start: Any
    dest: Any
    mandatory: tuple[Any, ...]
    stack: str
    time_limit: float
    constraints: RouteConstraints = NO_CONSTRAINTS


class Limits(NamedTuple):
    """The server's caps on a request."""

    max_mandatory: int
    max_time_limit: float
    stacks: tuple[str, ...]


def parse_json_body(raw: bytes) -> Any:
    """The request's JSON (a key given twice is refused)."""
    try:
        return json.loads(raw.decode("utf-8"), object_pairs_hook=no_duplicate_keys)
    except UnicodeDecodeError:
        raise RequestError(400, "the body is not UTF-8 text", "body") from None
    except (ValueError, RecursionError) as exc:
        raise RequestError(400, f"the body is not valid JSON: {exc}", "body") from None


def _terminal(value: Any, field: str, served: ServedGraph,
              report: list[dict[str, Any]]) -> Any:
    """A node id of the graph for ``value`` (snapping a point, recorded in ``report``)."""
    graph = served.graph
    if isinstance(value, list):
        problem = (point_problem(value, served.geographic)  # the map readers' own check
                   if not any(_beyond_double(v) for v in value)
                   else "a point's coordinates must be finite")
        if problem is not None:
            raise RequestError(400, f"{problem} (or a node id)", field, value)
        if served.snapper is None:
            raise RequestError(400, f"graph {served.name!r} has no node positions: give "
                                    "node ids", field, value)
        snap = served.snapper.snap((float(value[0]), float(value[1])))
        report.append({"field": field, "point": [float(v) for v in value],
                       "node": snap.node, "distance": float(snap.distance)})
        return snap.node
    if isinstance(value, bool) or not isinstance(value, int | str):
        raise RequestError(400, "a node id must be an integer or a string (or an [x, y] "
                                "point)", field, value)
    if value not in graph:
        raise RequestError(400, f"unknown node of graph {served.name!r}"
                                f"{graph.node_hint(value)}", field, value)
    return graph.node_ids[graph.index[value]]


def _beyond_double(value: Any) -> bool:
    """Whether ``value`` is a JSON integer too large for a float (``float()`` of it
    raises OverflowError rather than giving a number to check)."""
    return (isinstance(value, int) and not isinstance(value, bool)
            and abs(value) > sys.float_info.max)


def _time_limit(data: dict[str, Any], limits: Limits) -> float:
    if "time_limit" not in data or data["time_limit"] is None:
        return limits.max_time_limit
    value = data["time_limit"]
    if not is_time_limit(value):
        raise RequestError(400, TIME_LIMIT_RULE, "time_limit", value)
    if value > limits.max_time_limit:  # exact for an integer of any size: no float()
        raise RequestError(400, f"above the server's cap of {limits.max_time_limit:g} s",
                           "time_limit", value)
    return float(value)


def _stack(data: dict[str, Any], limits: Limits) -> str:
    value = data.get("stack")
    if value is None:
        return limits.stacks[0]
    if not isinstance(value, str) or value not in limits.stacks:
        raise RequestError(400, f"unknown stack; this server runs: {', '.join(limits.stacks)}",
                           "stack", value)
    return value


def _graph(data: dict[str, Any], graphs: dict[str, ServedGraph]) -> ServedGraph:
    name = data.get("graph")
    if name is None:
        return next(iter(graphs.values()))
    if not isinstance(name, str) or name not in graphs:
        raise RequestError(400, f"unknown graph; loaded: {', '.join(graphs)}", "graph", name)
    return graphs[name]


def parse_mission(data: Any, graphs: dict[str, ServedGraph],
                  limits: Limits) -> tuple[SolveJob, list[dict[str, Any]]]:
    """Check a request body; the job and the snapping report (one entry per point).

    Everything a client can get wrong is checked here, in the server's process; the
    worker's ``Mission.create`` checks the rest (an InputError there is a 400 too)."""
    if not isinstance(data, dict):
        raise RequestError(400, "the body must be a JSON object", "body",
                           type(data).__name__)
    for key in data:
        if key not in KEYS:
            raise RequestError(400, f"unknown field (fields: {', '.join(KEYS)})", key,
                               data[key])
    served = _graph(data, graphs)
    for key in ("start", "dest"):
        if key not in data:
            raise RequestError(400, "missing", key)
    mandatory = data.get("mandatory", [])
    if not isinstance(mandatory, list):
        raise RequestError(400, "must be a list of node ids or points", "mandatory",
                           mandatory)
    if len(mandatory) > limits.max_mandatory:
        raise RequestError(400, f"{len(mandatory)} mandatory nodes, above the server's "
                                f"cap of {limits.max_mandatory}", "mandatory", len(mandatory))
    stack = _stack(data, limits)
    time_limit = _time_limit(data, limits)
    report: list[dict[str, Any]] = []
    start = _terminal(data["start"], "start", served, report)
    dest = _terminal(data["dest"], "dest", served, report)
    nodes = tuple(_terminal(v, f"mandatory[{i}]", served, report)
                  for i, v in enumerate(mandatory))
    seen: set[Any] = set()
    for i, node in enumerate(nodes):
        if node in seen:
            raise RequestError(400, "duplicate mandatory node (a node is visited once, "
                                    "however often it is named)", f"mandatory[{i}]", node)
        seen.add(node)
    constraints = _constraints(data, served, {start, dest, *nodes})
    return SolveJob(served.name, start, dest, nodes, stack, time_limit, constraints), report


def _constraints(data: dict[str, Any], served: ServedGraph,
                 terminals: set[Any]) -> RouteConstraints:
    """The request's route constraints (their shapes; the worker's ``Mission.create``
    checks them against the graph, a refusal there is a 400 too), with the graph's
    no-through nodes (TNTP zone centroids) other than the mission's terminals."""
    try:
        given = constraints_from_dict(data, None)
        if AREA_KEY in data:  # resolved here: the worker gets the nodes and edges in it
            given = area_constraints(served.graph, data[AREA_KEY], given, terminals,
                                     served.geographic, None)[0]
    except InputError as exc:
        text = str(exc)  # its value already shortened (maneuver.errors.value_text)
        raise RequestError(400, text.split(": ", 1)[-1] if exc.field else text,
                           exc.field or "body", exc.value) from None
    return with_no_through(given, served.no_through, terminals)[0]
