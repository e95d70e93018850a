"""A mission on a map file: the cost attribute, points snapped to nodes, no-through
nodes (thesis §1.1: the online phase on the operator's own map).

``maneuver solve GRAPH INSTANCE --weight ATTR`` reads the graph with
:func:`~maneuver.problems.itinerary.maps.read_map` (OSMnx GraphML, OSM XML, TNTP,
maneuver's own files); the instance may give ``start``, ``dest`` and mandatory
entries as ``[x, y]`` points (``[lon, lat]`` on a geographic map), snapped to the
nearest node; what the reader did (the cost attribute, parallel edges dropped) and
the snapping report are kept on the mission (``Mission.origin``) and copied into the
result's ``stats["map"]`` and ``stats["snapped"]``; the zone centroids of a TNTP network (paths may
not pass through them unless they end there) become excluded nodes, less the
mission's own terminals.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from maneuver.problems.itinerary.constraints import with_no_through
from maneuver.problems.itinerary.formats.io import instance_from_dict
from maneuver.problems.itinerary.formats.json_files import read_json_file
from maneuver.problems.itinerary.maps import MapGraph, Snapper, read_map, resolve_points
from maneuver.problems.itinerary.maps.snapping import is_point
from maneuver.problems.itinerary.model import Mission

#: What the answer repeats of the map reader's stats (``MapGraph.stats``).
MAP_FACTS = ("format", "weight", "weight_default", "parallel_edges_dropped",
             "self_loops_dropped", "opposite_arcs_merged")


def gives_points(data: Any) -> bool:
    """Whether an instance object gives ``start``, ``dest`` or a mandatory entry as a
    point: only then is a snapper (a k-d tree, and scipy.spatial's import) needed."""
    if not isinstance(data, dict):
        return False
    mandatory = data.get("mandatory")
    entries = [data.get("start"), data.get("dest"),
               *(mandatory if isinstance(mandatory, list) else [])]
    return any(is_point(entry) for entry in entries)


def mission_on_map(mapped: MapGraph, data: Any, source: str | None = None,
                   snapper: Snapper | None = None) -> Mission:
    """The mission of an instance object on ``mapped`` (module docstring); ``snapper``:
    the map's, when the caller keeps one (a service), else one is built here."""
    graph = mapped.graph
    if snapper is None and graph.positions is not None and gives_points(data):
        snapper = Snapper(graph, mapped.geographic, source)
    resolved, report = resolve_points(data, graph, snapper, source,
                                      no_positions=mapped.stats.get("positions_missing"))
    mission = instance_from_dict(resolved, graph, source, geographic=mapped.geographic)
    constraints, added = with_no_through(mission.constraints, mapped.no_through,
                                         (mission.start, mission.dest, *mission.mandatory))
    facts = {key: mapped.stats[key] for key in MAP_FACTS if key in mapped.stats}
    if added:
        facts["no_through_excluded"] = added
    origin: dict[str, Any] = {"map": facts}
    if report:
        origin["snapped"] = report
    origin.update(mission.origin or {})  # what an excluded_area excluded
    return Mission.create(graph, mission.start, mission.dest, mission.mandatory,
                          source=source, name=mission.name, constraints=constraints,
                          origin=origin)


def read_map_mission(graph_path: Path, instance_path: Path,
                     weight: str | None = None) -> Mission:
    """``maneuver solve GRAPH INSTANCE [--weight ATTR]``."""
    mapped = read_map(graph_path, weight=weight, facts=False)  # the solve needs no slopes
    return mission_on_map(mapped, read_json_file(instance_path), str(instance_path))
