"""``read_map``: any graph file maneuver reads, as a :class:`MapGraph`.

The format follows the name, then the content where the name leaves it open:

==========================  =========================================================
``*.graphml``               GraphML, OSMnx's or maneuver's own (:mod:`.graphml`)
``*.osm``, ``*.osm.bz2``    OSM XML through OSMnx (:mod:`.osm_xml`, the ``osm`` extra)
``*.xml``                   GraphML when the root is ``<graphml>``, else OSM XML
``*_net.tntp``              a TNTP network (:mod:`.tntp`)
``*.json``                  node-link JSON (maneuver's own; ``maneuver import`` writes
                            it with the map's facts under ``"graph"``)
``*.edgelist|.txt|.csv``    edge lists (:mod:`..graph_formats`)
``*.tif``, ``*.tiff``       a GeoTIFF elevation model: a lattice or sampled terrain
                            graph (:mod:`..terrain`, the ``terrain`` extra)
==========================  =========================================================
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from maneuver.errors import InputError
from maneuver.problems.itinerary.formats import graph_formats
from maneuver.problems.itinerary.formats.json_files import read_json_file
from maneuver.problems.itinerary.maps.graphml import read_graphml_map
from maneuver.problems.itinerary.maps.mapgraph import MapGraph, check_lonlat_positions
from maneuver.problems.itinerary.maps.osm_xml import read_osm_map
from maneuver.problems.itinerary.maps.tntp import is_tntp_network, read_tntp_map
from maneuver.problems.itinerary.model import Graph, NodeId

#: Keys ``maneuver import`` writes in a node-link file's ``"graph"`` object.
META_WEIGHT = "weight_attribute"
META_GEOGRAPHIC = "geographic"
META_NO_THROUGH = "no_through"
META_SOURCE = "imported_from"

META_TERRAIN = "terrain"

MAP_SUFFIXES = (".graphml", ".osm", ".osm.bz2", ".xml", "_net.tntp", ".tif", ".tiff")


def map_format(path: Path) -> str:
    """``graphml``, ``osm``, ``tntp``, ``json`` or ``edgelist`` for ``path``."""
    name = path.name.lower()
    if name.endswith(".graphml"):
        return "graphml"
    if name.endswith((".osm", ".osm.bz2")):
        return "osm"
    if name.endswith(".xml"):
        try:
            with path.open("rb") as handle:
                head = handle.read(4096).lower()
        except FileNotFoundError:
            raise InputError("file not found", source=str(path)) from None
        except OSError as error:
            raise InputError(f"cannot read file: {error.strerror or error}",
                             source=str(path)) from None
        return "graphml" if b"<graphml" in head else "osm"
    if name.endswith((".tif", ".tiff", ".geotiff")):
        return "dem"
    if is_tntp_network(path):
        return "tntp"
    if name.endswith(".tntp"):
        raise InputError("a TNTP file that is not a network: give the '*_net.tntp' file "
                         "(node coordinates are found beside it)", source=str(path),
                         value=path.name)
    if name.endswith(graph_formats.JSON_SUFFIXES):
        return "json"
    if name.endswith(graph_formats.EDGE_LIST_SUFFIXES):
        return "edgelist"
    known = (*graph_formats.JSON_SUFFIXES, *graph_formats.EDGE_LIST_SUFFIXES, *MAP_SUFFIXES)
    raise InputError(f"unknown graph file extension; known: {', '.join(known)}",
                     source=str(path), value=path.suffix or "(none)")


def check_geographic(graph: Graph, source: str | None, prefix: str = "") -> None:
    """A node-link graph marked ``"geographic": true`` must hold lon/lat degrees."""
    check_lonlat_positions(graph.node_ids, graph.positions, source, f"{prefix}nodes")


#: The last terrain file read without its facts: ``(file identity, weight, directed,
#: data, graph)``.  ``maneuver solve`` reads the map for the solve (no slopes needed)
#: and again for its pictures (slopes needed): the second reading takes the parsed
#: file from here instead of parsing 70 MB of JSON twice.  One slot, taken once.
_DEFERRED: list[tuple[Any, ...]] = []


def _identity(path: Path) -> tuple[str, int, int] | None:
    try:
        status = path.stat()
    except OSError:
        return None
    return str(path.resolve()), status.st_mtime_ns, status.st_size


def _parsed(path: Path, weight: str | None, directed: bool | None, source: str,
            facts: bool) -> tuple[Any, Graph]:
    """The file's data (cost attribute applied) and graph, from :data:`_DEFERRED` when
    the same file was just read for its graph alone; kept there when this reading is
    for the graph alone (``facts=False``) and the file is a terrain's."""
    key = (_identity(path), weight, directed)
    deferred, _DEFERRED[:] = list(_DEFERRED), []
    if deferred and deferred[0][:3] == key and key[0] is not None:
        return deferred[0][3], deferred[0][4]
    data = read_json_file(path)
    meta = data.get("graph") if isinstance(data, dict) else None
    if weight is not None and weight != "weight" and isinstance(data, dict):
        data = _weight_from(data, weight, source)
    graph = graph_formats.graph_from_node_link(data, source, directed)
    if not facts and isinstance(meta, dict) and isinstance(meta.get(META_TERRAIN), dict):
        _DEFERRED[:] = [(*key, data, graph)]
    return data, graph


def _node_link_map(path: Path, weight: str | None, directed: bool | None,
                   facts: bool = True) -> MapGraph:
    source = str(path)
    data, graph = _parsed(path, weight, directed, source, facts)
    meta: dict[str, Any] = {}
    if isinstance(data, dict) and isinstance(data.get("graph"), dict):
        meta = data["graph"]
    stated = meta.get(META_WEIGHT)
    name = weight or (stated if isinstance(stated, str) else "weight")
    geographic = meta.get(META_GEOGRAPHIC) is True and graph.positions is not None
    if geographic:
        check_geographic(graph, source)
    no_through_raw = meta.get(META_NO_THROUGH, [])
    if not isinstance(no_through_raw, list):
        raise InputError("must be a list of node ids", source=source,
                         field=f"graph.{META_NO_THROUGH}", value=no_through_raw)
    no_through: list[NodeId] = []
    for node in no_through_raw:
        node = graph_formats.parse_node_id(node, source, f"graph.{META_NO_THROUGH}")
        if node not in graph:
            raise InputError("unknown node", source=source, field=f"graph.{META_NO_THROUGH}",
                             value=node)
        no_through.append(node)
    stats = {"format": "node-link json", "nodes": graph.n, "edges": graph.m,
             "directed": graph.directed, "weight": name}
    if isinstance(meta.get(META_SOURCE), str):
        stats[META_SOURCE] = meta[META_SOURCE]
    node_data: dict[str, Any] = {}
    edge_data: dict[str, Any] = {}
    if isinstance(meta.get(META_TERRAIN), dict) and isinstance(data, dict):
        stats[META_TERRAIN] = meta[META_TERRAIN]
        if facts:
            from maneuver.problems.itinerary.terrain.dem_map import (
                terrain_data_from_node_link,
            )

            node_data, edge_data = terrain_data_from_node_link(data, graph, source)
    return MapGraph(graph=graph, weight=name, stats=stats, geographic=geographic,
                    no_through=tuple(no_through), node_data=node_data, edge_data=edge_data)


def _weight_from(data: dict[str, Any], weight: str, source: str) -> dict[str, Any]:
    """Node-link data whose ``weight`` is each edge's ``weight`` attribute."""
    key = "links" if "links" in data else "edges"
    items = data.get(key)
    if not isinstance(items, list):
        return data
    edges = []
    for i, item in enumerate(items):
        if isinstance(item, dict):
            if weight not in item:
                raise InputError(f"edge has no {weight!r} attribute", source=source,
                                 field=f"{key}[{i}].{weight}")
            item = {**item, "weight": item[weight]}
        edges.append(item)
    return {**data, key: edges}


def read_map(path: str | Path, weight: str | None = None,
             directed: bool | None = None, *, network: str | None = None,
             dem: str | Path | None = None, facts: bool = True,
             **terrain: Any) -> MapGraph:
    """Read any graph file maneuver knows as a :class:`MapGraph`.

    ``weight`` names the edge attribute (GraphML, OSM, node-link JSON) or the TNTP
    column that is the cost; ``None`` takes each format's default (``weight``;
    ``length`` for OSMnx graphs and TNTP).  ``directed=None`` keeps the file's own
    direction.  An OSM map (OSM XML, OSMnx GraphML) keeps its ways' tags
    (:mod:`.osm_tags`); ``network="off-road"`` keeps only its tracks, paths,
    unclassified and service ways, and ``dem`` (a GeoTIFF's path) gives every edge its
    slope (:mod:`~maneuver.problems.itinerary.terrain.osm_profiles`).  An elevation
    model's ``weight`` is its cost model (``length``, ``time``, ``energy``) and
    ``terrain`` takes the options of
    :func:`~maneuver.problems.itinerary.terrain.read_dem_map` (``step``, ``nodes``,
    ``seed``, ``max_slope``, ``bbox``, ``vehicle``).  ``facts=False`` skips reading a
    node-link terrain file's elevations and slopes (a solve needs only the graph: on a
    131k-cell lattice that is a second saved; the pictures read them again).
    """
    path = Path(path)
    kind = map_format(path)
    osm_options = {key: value for key, value in (("network", network), ("dem", dem))
                   if value is not None}
    if osm_options and kind not in ("graphml", "osm"):
        name = sorted(osm_options)[0]
        raise InputError(f"{name}: an option of OSM maps (OSM XML, OSMnx GraphML), not "
                         "of this map", source=str(path), field=name,
                         value=str(osm_options[name]))
    if kind == "dem":
        from maneuver.problems.itinerary.terrain.dem_map import read_dem_map

        return read_dem_map(path, weight, directed, **terrain)
    if terrain:
        raise InputError(f"{', '.join(sorted(terrain))}: options of an elevation model "
                         "(.tif), not of this map", source=str(path),
                         field=sorted(terrain)[0])
    if kind == "graphml":
        return read_graphml_map(path, weight, directed, network=network, dem=dem)
    if kind == "osm":
        return read_osm_map(path, weight, directed, network=network, dem=dem)
    if kind == "tntp":
        return read_tntp_map(path, weight, directed)
    if kind == "json":
        return _node_link_map(path, weight, directed, facts)
    if weight not in (None, "weight"):
        raise InputError("an edge list has one cost column: --weight applies to GraphML, "
                         "OSM, TNTP and node-link JSON files", source=str(path),
                         field="weight", value=weight)
    graph = graph_formats.read_edge_list(path, bool(directed))
    return MapGraph(graph=graph, weight="weight",
                    stats={"format": "edge list", "nodes": graph.n, "edges": graph.m,
                           "directed": graph.directed, "weight": "weight"})


def read_graph(path: str | Path, directed: bool | None = None,
               weight: str | None = None) -> Graph:
    """Read a graph; the format follows the extension (thesis §3.1: any graph file
    maneuver knows, :mod:`~maneuver.problems.itinerary.formats.graph_formats` for
    its own).

    ``directed=None`` keeps what the file says (edge lists: undirected).  ``weight``
    names the edge attribute (or TNTP column) that is the cost; ``None`` keeps each
    format's default.  Road maps (OSMnx GraphML, OSM XML, TNTP) go through
    :func:`read_map`, which also reports what the reading did (parallel edges
    dropped, the attribute chosen, zone centroids).
    """
    path = Path(path)
    name = path.name.lower()
    own_suffixes = graph_formats.JSON_SUFFIXES + graph_formats.EDGE_LIST_SUFFIXES
    if weight is None and name.endswith(own_suffixes):
        if name.endswith(graph_formats.JSON_SUFFIXES):
            return graph_formats.graph_from_node_link(read_json_file(path), str(path),
                                                      directed)
        return graph_formats.read_edge_list(path, bool(directed))
    return read_map(path, weight=weight, directed=directed).graph
