"""GraphML road maps: maneuver's own files and those OSMnx writes (``save_graphml``).

networkx's reader (ElementTree, data only) converts every value by the type its
``<key>`` declares.  OSMnx declares every attribute ``string`` (``length="8.37"``),
so in an OSMnx file (graph attribute ``created_with`` starting with ``OSMnx``) the
cost attribute and ``x``/``y`` are parsed as numbers; an attribute that does not
parse is an error naming it.  In other files a string-typed cost is refused (its key
should declare ``attr.type="double"``).

Node ids: GraphML ids are strings.  A node with ``id_type="int"`` (maneuver's own
files) gets an int id; in an OSMnx file every id written as a decimal integer (an
OSM node id) becomes an int, so users type ``53055512``, not ``"53055512"``.  Other
ids stay strings.  ``x``/``y`` on every node become positions; they are lon/lat when
the OSMnx graph's ``crs`` is ``epsg:4326`` (OSMnx's default, unprojected).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING, Any
from xml.etree import ElementTree

from maneuver.errors import InputError
from maneuver.problems.itinerary.maps.mapgraph import MapGraph
from maneuver.problems.itinerary.maps.networkx_maps import map_from_networkx
from maneuver.problems.itinerary.maps.osm_tags import osm_map
from maneuver.problems.itinerary.model import NodeId

if TYPE_CHECKING:  # imported where a GraphML file is read, so that a solve on
    import networkx as nx  # another format does not pay networkx's start-up

_DECIMAL = re.compile(r"[+-]?[0-9]+")
GEOGRAPHIC_CRS = ("epsg:4326", "wgs84", "+proj=longlat")


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def check_structure(path: Path, source: str) -> None:
    """Refuse what networkx's reader would silently repair.

    networkx merges a second ``<node id="a">`` into the first (its data overwrites the
    first's positions) and adds any node an edge names without declaring it (a node
    without ``x``/``y``, so every position is lost).  Both are broken files: the first
    duplicate id, or the first edge end that no ``<node>`` declares, is named.
    """
    declared: set[str] = set()
    ends: list[tuple[str, str, str]] = []
    for _, element in ElementTree.iterparse(path):
        kind = _local(element.tag)
        if kind == "node":
            node = element.get("id", "")
            if node in declared:
                raise InputError("two <node> elements have the same id", source=source,
                                 field="node id", value=node)
            declared.add(node)
        elif kind == "edge":
            label = element.get("id") or f"{element.get('source')}->{element.get('target')}"
            ends += [(label, "source", element.get("source", "")),
                     (label, "target", element.get("target", ""))]
        if kind in ("node", "edge"):
            element.clear()
    for label, end, node in ends:
        if node not in declared:
            raise InputError(f"edge {label!r}: its {end} is not a declared <node>",
                             source=source, field=f"edge {end}", value=node)


def load_graphml(path: Path) -> nx.Graph:
    """networkx's reading of ``path``; any failure is an InputError naming the file."""
    import networkx as nx

    source = str(path)
    try:
        raw = nx.read_graphml(path)
    except FileNotFoundError:
        raise InputError("file not found", source=source) from None
    except Exception as error:  # any parser failure is bad input, never a traceback
        raise InputError(f"bad GraphML: {type(error).__name__}: {error}",
                         source=source) from None
    check_structure(path, source)
    return raw


def _int64(node: Any) -> int | None:
    """``node`` as an int when it is an ASCII decimal within 64 bits, else ``None``
    (``int()`` alone takes other scripts' digits and thousand-digit strings)."""
    if not isinstance(node, str) or not _DECIMAL.fullmatch(node) or len(node) > 20:
        return None
    value = int(node)
    return value if -(2**63) <= value < 2**63 else None


def is_osmnx(raw: nx.Graph) -> bool:
    """Whether OSMnx wrote the file (it records ``created_with="OSMnx x.y"``)."""
    created = raw.graph.get("created_with")
    return isinstance(created, str) and created.strip().lower().startswith("osmnx")


def typed_ids(raw: nx.Graph, osmnx: bool, source: str) -> dict[Any, NodeId]:
    """The id of each node once typed (see the module docstring)."""
    relabel: dict[Any, NodeId] = {}
    for node, data in raw.nodes(data=True):
        number = _int64(node)
        if data.get("id_type") == "int":
            if number is None:
                raise InputError("id_type is 'int' but the id is not a 64-bit integer",
                                 source=source, field="node", value=node)
            relabel[node] = number
        elif osmnx and number is not None:
            relabel[node] = number
        else:
            relabel[node] = node
    if len(set(relabel.values())) != len(relabel):
        raise InputError("two nodes have the same id once typed", source=source,
                         field="node")
    return relabel


def read_graphml_map(path: str | Path, weight: str | None = None,
                     directed: bool | None = None, *, network: str | None = None,
                     dem: str | Path | None = None) -> MapGraph:
    """Read a GraphML file (OSMnx's or maneuver's own) as a :class:`MapGraph`; an
    OSMnx file's edges keep their OSM tags (``network``, ``dem``:
    :func:`.osm_tags.osm_map`)."""
    path = Path(path)
    source = str(path)
    raw = load_graphml(path)
    osmnx = is_osmnx(raw)
    crs = str(raw.graph.get("crs", "")).strip().lower()
    geographic = osmnx and any(crs.startswith(name) for name in GEOGRAPHIC_CRS)
    stats: dict[str, Any] = {"format": "graphml (OSMnx)" if osmnx else "graphml",
                             "multigraph": raw.is_multigraph()}
    reading = {"weight": weight, "directed": directed, "osmnx": osmnx,
               "parse_strings": osmnx, "geographic": geographic}
    if osmnx:
        stats["created_with"] = raw.graph.get("created_with")
        stats["crs"] = raw.graph.get("crs")
        return osm_map(raw, typed_ids(raw, osmnx, source), network=network, dem=dem,
                       source=source, stats=stats, **reading)
    for name, value in (("network", network), ("dem", dem)):
        if value is not None:
            raise InputError(f"{name} applies to OSM maps (OSM XML, OSMnx GraphML); "
                             "this GraphML file was not written by OSMnx", source=source,
                             field=name, value=str(value))
    return map_from_networkx(raw, typed_ids(raw, osmnx, source), source=source,
                             stats=stats, string_hint=" (declare the key attr.type='double')",
                             **reading)
