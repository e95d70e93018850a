"""OpenStreetMap XML extracts (``.osm``, ``.osm.bz2``, ``.xml``) through OSMnx.

OSMnx (the optional ``osm`` extra, imported only here and only when such a file is
read) builds the street MultiDiGraph with ``graph_from_xml``; this module turns it
into a :class:`MapGraph` with the same rules as an OSMnx GraphML file: OSM node ids as
ints, ``x``/``y`` as lon/lat, ``length`` (metres) as the default cost, the cheapest of
parallel edges kept, the way tags of :mod:`.osm_tags` beside the cost.

``graph_from_xml`` makes an edge of every way of the file, buildings and land-use
outlines included, and by default keeps only the largest weakly connected component:
a track that the extract's clipping cut off from the streets (the Bavaria extract's
grade3 track) would be lost with the buildings.  So the graph is built unsimplified
with every component (``retain_all=True``), the ways without a ``highway`` tag (no
road: outlines, multipolygon members) are dropped with the nodes they leave alone,
and then OSMnx simplifies it (only intersections and dead ends stay nodes, each edge
has its summed ``length``).  Every road component stays (``stats["road_components"]``
counts them): on a map whose streets are one component, its graph is the one
``graph_from_xml(path, simplify=True)`` gives, plus the road islands.  OSMnx keeps
only the way tags of its ``settings.useful_tags_way``; ``tracktype``, ``surface`` and
``smoothness`` are added to it while the file is read.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from maneuver.errors import InputError, MissingDependencyError
from maneuver.problems.itinerary.maps.mapgraph import MapGraph
from maneuver.problems.itinerary.maps.osm_tags import STRING_TAGS, WIDTH_TAG, osm_map

OSM_SUFFIXES = (".osm", ".osm.bz2", ".xml")


def _osmnx(source: str) -> Any:
    try:
        return importlib.import_module("osmnx")
    except ImportError:
        raise MissingDependencyError(f"reading {source} (OSM XML)", "osmnx", "osm") from None


def road_graph(osmnx: Any, path: Path) -> Any:
    """The simplified MultiDiGraph of every way with a ``highway`` tag (module
    docstring), the tags of :mod:`.osm_tags` on its edges."""
    settings = osmnx.settings
    useful = list(settings.useful_tags_way)
    settings.useful_tags_way = useful + [tag for tag in (*STRING_TAGS, WIDTH_TAG)
                                         if tag not in useful]
    try:
        raw = osmnx.graph_from_xml(path, simplify=False, retain_all=True)
    finally:
        settings.useful_tags_way = useful
    raw.remove_edges_from([(u, v, k) for u, v, k, data in raw.edges(keys=True, data=True)
                           if not data.get("highway")])
    raw.remove_nodes_from([node for node in list(raw.nodes) if raw.degree(node) == 0])
    if raw.number_of_edges() == 0:
        raise ValueError("no way of the file has a highway tag")
    return osmnx.simplification.simplify_graph(raw)


def read_osm_map(path: str | Path, weight: str | None = None,
                 directed: bool | None = None, *, network: str | None = None,
                 dem: str | Path | None = None) -> MapGraph:
    """Read an OSM XML extract through OSMnx as a :class:`MapGraph` (module
    docstring); ``network`` and ``dem``: see :func:`.osm_tags.osm_map`."""
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise InputError("file not found", source=source)
    osmnx = _osmnx(source)
    try:
        raw = road_graph(osmnx, path)
    except Exception as error:  # a bad extract is bad input, never a traceback
        raise InputError(f"bad OSM XML: {type(error).__name__}: {error}",
                         source=source) from None
    relabel = {node: node for node in raw.nodes}
    stats = {"format": "osm xml (OSMnx graph_from_xml)",
             "created_with": raw.graph.get("created_with"), "multigraph": True}
    return osm_map(raw, relabel, network=network, dem=dem, source=source, stats=stats,
                   weight=weight, directed=directed, osmnx=True, parse_strings=True,
                   geographic=True)
