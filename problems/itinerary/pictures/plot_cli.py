"""``maneuver plot RESULT.json GRAPH [INSTANCE] --out itinerary.png [--geojson FILE]``:
the picture (and GeoJSON) of a result solved earlier (docs/pictures.md).

The result is the JSON ``maneuver solve --json`` prints; GRAPH is any graph file
:func:`~maneuver.problems.itinerary.maps.loading.read_graph` reads, or a mission file
(graph and mission in one, like ``examples/crisis-22.json``).  The mission's terminals
come from INSTANCE when given, else from the mission file, else from the result itself:
the path's ends are the start and the destination and ``solution.order`` the mandatory
nodes.  A result whose path is no walk of GRAPH (an unknown node, a step along no edge)
was solved on another graph: one line names the file and the node or edge.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from maneuver.errors import InputError
from maneuver.problems.itinerary.formats.graph_formats import JSON_SUFFIXES
from maneuver.problems.itinerary.formats.io import mission_from_dict, read_instance
from maneuver.problems.itinerary.formats.json_files import read_json_file, read_text_file
from maneuver.problems.itinerary.maps.loading import META_TERRAIN, read_graph, read_map
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.problems.itinerary.pictures.geojson import write_geojson
from maneuver.problems.itinerary.pictures.plot import (
    DEFAULT_SIZE,
    draw_itinerary,
    picture_format,
    save_drawing,
)
from maneuver.problems.itinerary.pictures.terrain import map_terrain
from maneuver.problems.itinerary.pictures.walk import find_node, path_indices
from maneuver.problems.itinerary.terrain.elevation import is_dem_file
from maneuver.result import Result


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``maneuver plot``."""
    parser.add_argument("result", type=Path, help="a Result JSON file (maneuver solve --json)")
    parser.add_argument("graph", type=Path,
                        help="the graph the result was solved on (any graph file), or "
                             "a mission file")
    parser.add_argument("instance", type=Path, nargs="?", default=None,
                        help="the instance file (start, dest, mandatory); default: the "
                             "mission file, else the result's path ends and order")
    parser.add_argument("--out", type=Path, default=None,
                        help="the picture to write, .png or .svg")
    parser.add_argument("--geojson", type=Path, default=None,
                        help="also write the itinerary as GeoJSON to this file")
    parser.add_argument("--weight", default=None, metavar="ATTR",
                        help="the edge attribute that is the cost, as for 'maneuver solve' "
                             "(e.g. length for OSMnx GraphML)")
    parser.add_argument("--title", default=None, help="the figure's title "
                        "(default: the mission's name)")
    parser.add_argument("--size", default=f"{DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]}",
                        help="the map panel in pixels, WIDTHxHEIGHT")
    parser.add_argument("--dem", type=Path, default=None, metavar="DEM.tif",
                        help="an elevation model whose relief is drawn under a lon/lat map "
                             "(default: the map's own, or its nodes' elevations)")
    parser.add_argument("--contours", action="store_true",
                        help="draw contour lines over the relief (terrain maps)")
    parser.add_argument("--no-relief", dest="relief", action="store_false",
                        help="draw no relief under a terrain map")


def read_result(path: Path) -> Result:
    """The Result JSON in ``path``; an unreadable one names the file."""
    text = read_text_file(path)
    try:
        return Result.from_json(text)
    except InputError as error:
        raise InputError(str(error), source=str(path)) from None


def _size(text: str) -> tuple[int, int]:
    parts = str(text).lower().split("x")
    if len(parts) == 2 and all(p.strip().isdigit() for p in parts):
        return int(parts[0]), int(parts[1])
    raise InputError("expected WIDTHxHEIGHT in pixels", field="--size", value=text)


def read_graph_or_mission(path: Path, weight: str | None = None
                          ) -> tuple[Graph, Mission | None]:
    """A graph file, or a mission file (its graph and its mission); ``weight`` names
    the edge attribute that is the cost (graph files only)."""
    graph, mission, _ = read_graph_map_or_mission(path, weight)
    return graph, mission


def read_graph_map_or_mission(path: Path, weight: str | None = None
                              ) -> tuple[Graph, Mission | None, Any]:
    """:func:`read_graph_or_mission`, with the
    :class:`~maneuver.problems.itinerary.maps.MapGraph` of a terrain map (an elevation
    model, a node-link JSON with a ``"terrain"`` under ``"graph"``; ``None`` otherwise),
    whose heights and slopes the picture draws."""
    terrain_json = False
    if path.suffix.lower() in JSON_SUFFIXES:
        data = read_json_file(path)
        if isinstance(data, dict) and "graph" in data and "nodes" not in data:
            mission = mission_from_dict(data, str(path))
            return mission.graph, mission, None
        meta = data.get("graph") if isinstance(data, dict) else None
        terrain_json = isinstance(meta, dict) and META_TERRAIN in meta
    if is_dem_file(path) or terrain_json:
        mapped = read_map(path, weight=weight)
        return mapped.graph, None, mapped
    return (read_graph(path) if weight is None else read_graph(path, weight=weight)), None, None


def mission_from_result(graph: Graph, result: Result, source: str,
                        graph_name: str) -> Mission:
    """Start, destination and mandatory nodes read off the result: the ends of its path
    and ``solution.order`` (a multi-criteria result, without an order, has no
    mandatory nodes then)."""
    solution = result.solution if isinstance(result.solution, dict) else {}
    path = solution.get("path")
    if not isinstance(path, list) or not path:
        raise InputError(f"the result has no path (status {result.status}); give the "
                         "INSTANCE file to draw its mission", source=source,
                         field="solution.path")
    indices, _ = path_indices(graph, path, source=source, graph_name=graph_name)
    order = solution.get("order")
    if order is not None and not isinstance(order, list):
        raise InputError("expected a list of node ids", source=source,
                         field="solution.order", value=order)
    ids = graph.node_ids
    mandatory = []
    for position, node in enumerate(order or []):
        index = find_node(graph, node)
        if index is None:
            raise InputError(f"node {node!r} is not a node of the graph of {graph_name} "
                             "(is it the graph the result was solved on?)", source=source,
                             field=f"solution.order[{position}]")
        mandatory.append(ids[index])
    return Mission.create(graph, ids[indices[0]], ids[indices[-1]], mandatory,
                          source=source)


def _check_ends(mission: Mission, result: Result, source: str, instance: str,
                graph_name: str) -> None:
    """The result's path must run from the mission's start to its destination."""
    solution = result.solution if isinstance(result.solution, dict) else {}
    path = solution.get("path")
    if not isinstance(path, list) or not path:
        return
    ids = mission.graph.node_ids
    indices, _ = path_indices(mission.graph, path, source=source, graph_name=graph_name)
    for field, got, want in (("solution.path[0]", indices[0], mission.start_index),
                             ("solution.path[-1]", indices[-1], mission.dest_index)):
        if got != want:
            role = "start" if field.endswith("[0]") else "destination"
            raise InputError(f"the path runs through {ids[got]!r} where the {role} of "
                             f"{instance} is {ids[want]!r} (is it this result's mission?)",
                             source=source, field=field)


def _check_cost(graph: Graph, result: Result, source: str, graph_name: str) -> None:
    """An itinerary result's ``solution.cost`` must be its path's cost on the graph: the
    same walk with another total was solved on other weights (another ``--weight``, an
    edited graph), and its cumulative costs would be wrong."""
    solution = result.solution if isinstance(result.solution, dict) else {}
    path, cost = solution.get("path"), solution.get("cost")
    if not isinstance(path, list) or not path or isinstance(cost, bool) \
            or not isinstance(cost, int | float) or not math.isfinite(cost):
        return
    _, steps = path_indices(graph, path, source=source, graph_name=graph_name)
    total = math.fsum(steps)
    if not math.isclose(total, cost, rel_tol=1e-6, abs_tol=1e-6):
        raise InputError(f"the path costs {total:.6g} on the graph of {graph_name}, not "
                         f"{cost:.6g} (solved on other weights? see --weight)",
                         source=source, field="solution.cost")


def run(args: argparse.Namespace, host: Any = None) -> int:
    """Read the result, the graph and the mission; write the picture and/or GeoJSON."""
    if args.out is None and args.geojson is None:
        raise InputError("nothing to write: give --out PICTURE and/or --geojson FILE",
                         field="--out")
    if args.out is not None:
        picture_format(args.out)
    size = _size(args.size)
    source = str(args.result)
    result = read_result(args.result)
    graph, mission, mapped = read_graph_map_or_mission(args.graph,
                                                       getattr(args, "weight", None))
    if args.instance is not None and mapped is not None:  # points snapped as solve does
        from maneuver.problems.itinerary.maps.missions import mission_on_map

        mission = mission_on_map(mapped, read_json_file(args.instance), str(args.instance))
        _check_ends(mission, result, source, str(args.instance), str(args.graph))
    elif args.instance is not None:
        mission = read_instance(args.instance, graph)
        _check_ends(mission, result, source, str(args.instance), str(args.graph))
    elif mission is not None:
        _check_ends(mission, result, source, str(args.graph), str(args.graph))
    else:
        mission = mission_from_result(graph, result, source, str(args.graph))
    _check_cost(graph, result, source, str(args.graph))
    if args.geojson is not None and graph.positions is None:
        raise InputError("the graph has no node positions and GeoJSON needs coordinates",
                         source=str(args.graph), field="positions")
    dem = getattr(args, "dem", None)
    terrain = None
    if graph.positions is not None and (mapped is not None or dem is not None):
        terrain = map_terrain(mapped, graph, map_path=args.graph, dem=dem,
                              relief=getattr(args, "relief", True) and args.out is not None)
    if args.out is not None:
        drawing = draw_itinerary(mission, result, title=args.title, size=size,
                                 svg=picture_format(args.out) == "svg", source=source,
                                 graph_name=str(args.graph), terrain=terrain,
                                 contours=getattr(args, "contours", False))
        save_drawing(drawing, args.out)
        print(f"wrote {args.out}" + (f" ({drawing.note})" if drawing.note else ""))
    if args.geojson is not None:
        write_geojson(mission, result, args.geojson, source=source, terrain=terrain)
        print(f"wrote {args.geojson}")
    return 0
