"""OpenStreetMap XML extracts (``.osm``, ``.osm.bz2``, ``.xml``) through OSMnx.

OSMnx (the optional ``osm`` extra, imported only here and only when such a file is
read) builds the drivable-street MultiDiGraph with ``graph_from_xml`` (simplified:
only intersections and dead ends stay nodes, each edge carries its ``length`` in
metres); this module turns it into a :class:`MapGraph` with the same rules as an
OSMnx GraphML file: OSM node ids as ints, ``x``/``y`` as lon/lat, ``length`` as the
default cost, the cheapest of parallel edges kept.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from maneuver.errors import InputError, MissingDependencyError
from maneuver.problems.itinerary.maps.mapgraph import MapGraph
from maneuver.problems.itinerary.maps.networkx_maps import map_from_networkx

OSM_SUFFIXES = (".osm", ".osm.bz2", ".xml")


def _osmnx(source: str) -> Any:
    try:
        return importlib.import_module("osmnx")
    except ImportError:
        raise MissingDependencyError(f"reading {source} (OSM XML)", "osmnx", "osm") from None


def read_osm_map(path: str | Path, weight: str | None = None,
                 directed: bool | None = None) -> MapGraph:
    """Read an OSM XML extract with ``osmnx.graph_from_xml`` as a :class:`MapGraph`."""
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise InputError("file not found", source=source)
    osmnx = _osmnx(source)
    try:
        raw = osmnx.graph_from_xml(path, simplify=True)
    except Exception as error:  # a bad extract is bad input, never a traceback
        raise InputError(f"bad OSM XML: {type(error).__name__}: {error}",
                         source=source) from None
    relabel = {node: node for node in raw.nodes}
    stats = {"format": "osm xml (OSMnx graph_from_xml)",
             "created_with": raw.graph.get("created_with"), "multigraph": True}
    return map_from_networkx(raw, relabel, source=source, weight=weight, directed=directed,
                             osmnx=True, parse_strings=True, geographic=True, stats=stats)
