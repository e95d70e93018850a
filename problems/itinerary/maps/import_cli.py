"""``maneuver import SRC OUT``: a road map into maneuver's own graph file.

Reading an OSM extract goes through OSMnx and a GraphML file through XML parsing on
every solve; importing once gives a node-link JSON file that loads fast, keeps the
OSM ids and the lon/lat positions, and records under its ``"graph"`` object what the
map said (the cost attribute, ``geographic``, the TNTP zone centroids a path may not
pass through), so that :func:`~maneuver.problems.itinerary.maps.read_map` gets the
same :class:`~maneuver.problems.itinerary.maps.MapGraph` back.  Other output
extensions (``.graphml``, edge lists) go through ``write_graph`` and keep the graph
only.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from maneuver.errors import InputError
from maneuver.problems.itinerary.formats.graph_formats import (
    JSON_SUFFIXES,
    graph_to_node_link,
    write_graph,
)
from maneuver.problems.itinerary.formats.json_files import write_json_file
from maneuver.problems.itinerary.maps.loading import (
    META_GEOGRAPHIC,
    META_NO_THROUGH,
    META_SOURCE,
    META_WEIGHT,
    read_map,
)
from maneuver.problems.itinerary.maps.mapgraph import MapGraph
from maneuver.problems.itinerary.terrain.cli_options import (
    META_TERRAIN,
    add_terrain_arguments,
    terrain_facts,
    terrain_node_link,
    terrain_options,
)

HELP = ("convert a road map (OSMnx GraphML, OSM XML, TNTP; an OSM map with the slopes "
        "of a DEM beside it) or an elevation model (GeoTIFF) into maneuver's graph file")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``maneuver import``."""
    parser.add_argument("src", type=Path,
                        help="map file: .graphml, .osm, .osm.bz2, .xml, *_net.tntp, a "
                             "GeoTIFF elevation model .tif (or any graph file maneuver "
                             "reads)")
    parser.add_argument("out", type=Path,
                        help="graph file to write: .json (node-link, keeps the map's facts), "
                             ".graphml, .edgelist, .txt or .csv")
    parser.add_argument("--weight", metavar="ATTR", default=None,
                        help="edge attribute (TNTP: column) that is the cost; default "
                             "'weight', else 'length' for OSMnx and TNTP files")
    osm = parser.add_argument_group("OSM maps (OSM XML, OSMnx GraphML; docs/file-formats.md, "
                                    "'Road maps')")
    osm.add_argument("--network", metavar="NAME", default=None,
                     help="'all' (default): every way; 'off-road': only tracks, paths, "
                          "unclassified and service ways")
    osm.add_argument("--dem", metavar="DEM.tif", type=Path, default=None,
                     help="an elevation model under the map: every edge gets its 3-D "
                          "length, gain, loss and maximum slope")
    add_terrain_arguments(parser.add_argument_group(
        "elevation models (.tif; docs/file-formats.md, 'Elevation models')"))
    direction = parser.add_mutually_exclusive_group()
    direction.add_argument("--directed", dest="directed", action="store_true", default=None,
                           help="read the map as directed (the default for road maps)")
    direction.add_argument("--undirected", dest="directed", action="store_false",
                           help="read the map as undirected (opposite arcs: the cheaper "
                                "is kept)")


def map_to_node_link(road: MapGraph, src: Path) -> dict[str, Any]:
    """Node-link data of the map's graph, the map's facts under ``"graph"`` (and a
    terrain's elevations and slopes on its nodes and edges)."""
    meta = {META_WEIGHT: road.weight, META_GEOGRAPHIC: road.geographic,
            META_NO_THROUGH: list(road.no_through), META_SOURCE: src.name}
    if META_TERRAIN in road.stats or road.node_data or road.edge_data:
        meta[META_TERRAIN] = terrain_facts(road)
        header = {"directed": road.graph.directed, "multigraph": False, "graph": meta}
        return terrain_node_link(road, header)
    data = graph_to_node_link(road.graph)
    data["graph"] = meta
    return data


def import_map(src: Path, out: Path, weight: str | None = None,
               directed: bool | None = None, **terrain: Any) -> MapGraph:
    """Read ``src`` and write it to ``out``; returns what was read (``terrain``: the
    options of an elevation model, :func:`add_terrain_arguments`, and of an OSM map,
    ``network`` and ``dem``)."""
    if src.resolve() == out.resolve():
        raise InputError("the output would overwrite the map being imported",
                         source=str(out), field="out", value=str(out))
    road = read_map(src, weight=weight, directed=directed, **terrain)
    if out.name.lower().endswith(JSON_SUFFIXES):
        write_json_file(out, map_to_node_link(road, src))
    else:
        write_graph(road.graph, out)
    return road


def summary(road: MapGraph, src: Path, out: Path) -> str:
    """The one line ``maneuver import`` prints."""
    stats = road.stats
    kind = "directed" if road.graph.directed else "undirected"
    parts = [f"{src} -> {out}: {road.graph.n} nodes, {road.graph.m} {kind} edges",
             f"weight {road.weight!r}",
             f"{stats.get('parallel_edges_dropped', 0)} parallel edges dropped"]
    if stats.get("opposite_arcs_merged"):
        parts.append(f"{stats['opposite_arcs_merged']} opposite arcs merged")
    if road.no_through:
        parts.append(f"{len(road.no_through)} no-through zone centroids")
    if stats.get("network", "all") != "all":
        parts.append(f"network {stats['network']!r}")
    if "dem" in stats:
        parts.append(f"slopes from {Path(stats['dem']).name}, "
                     f"{stats['edges_without_profile']} edges without profile "
                     "(nodata or off the raster)")
    if "cost" in stats:
        parts.append(f"{stats.get('edges_too_steep', 0)} edges too steep, "
                     f"{stats.get('edges_over_holes', 0)} over nodata")
    parts.append("lon/lat positions" if road.geographic else
                 "planar positions" if road.graph.positions is not None else "no positions")
    return ", ".join(parts)


def run(args: argparse.Namespace, host: Any = None) -> int:
    """Import the map; print one line (errors propagate as InputError, exit 2)."""
    src, out = Path(args.src), Path(args.out)
    options = terrain_options(args, src)  # sets args.weight from --cost: read it after
    for key in ("network", "dem"):
        if getattr(args, key, None) is not None:
            options[key] = getattr(args, key)
    road = import_map(src, out, weight=args.weight, directed=args.directed, **options)
    print(summary(road, src, out))
    lost = not out.name.lower().endswith(JSON_SUFFIXES)
    if lost and road.no_through:
        print(f"warning: {out.suffix} files cannot record the {len(road.no_through)} "
              "no-through zone centroids; write .json to keep them", file=sys.stderr)
    return 0
