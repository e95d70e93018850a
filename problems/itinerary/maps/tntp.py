"""TNTP road networks (``*_net.tntp``, the TransportationNetworks collection).

A network file is a metadata block (``<NUMBER OF NODES> 933`` ... ending with
``<END OF METADATA>``), a header comment naming the columns (``~ init_node
term_node capacity length free_flow_time b power speed toll link_type ;``), then one
directed link per line, whitespace-separated, ending in ``;``.  Any column can be the
cost (``--weight``, default ``length``); the file's units are kept (miles, feet,
minutes: the collection does not agree on one).

Node coordinates come from a sibling file of the same network name when one exists
(the names are matched without regard to case): ``<name>_node.tntp`` (``node x y
;`` lines; lon/lat when every value fits, else planar) or ``<name>_nodes.geojson``
(GeoJSON Points with an ``id`` property; lon/lat by RFC 7946).

Zone centroids: nodes numbered below ``<FIRST THRU NODE>`` are traffic-zone
centroids that a path may start or end at but must not pass through; they are
returned as :attr:`MapGraph.no_through`.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary.formats.json_files import read_json_file, read_text_file
from maneuver.problems.itinerary.maps.mapgraph import MapGraph, build_map, lonlat_in_range

TNTP_SUFFIX = "_net.tntp"
DEFAULT_COLUMNS = ("init_node", "term_node", "capacity", "length", "free_flow_time", "b",
                   "power", "speed", "toll", "link_type")
DEFAULT_WEIGHT = "length"
_METADATA = re.compile(r"<([^>]+)>\s*(.*)")
#: ASCII digits only: ``\d``, ``int()`` and ``float()`` also take other scripts' digits
#: (a fullwidth "１" would be read as node 1).
_INTEGER = re.compile(r"[+-]?[0-9]+")
_NUMBER = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?"
                     r"|[+-]?(inf|infinity|nan)", re.IGNORECASE)
_ID_KEYS = ("id", "node", "node_id", "nodeid")


def is_tntp_network(path: Path) -> bool:
    """Whether ``path`` names a TNTP network file (``*_net.tntp``)."""
    return path.name.lower().endswith(TNTP_SUFFIX)


#: The largest node number or count read: TNTP numbers nodes 1..n, and a bound keeps
#: ``int()`` away from thousand-digit tokens (Python refuses above 4300 digits).
MAX_NUMBER = 2**63 - 1


def _bounded_int(text: str) -> int | None:
    """``text`` as an int in ``[0, MAX_NUMBER]``, else ``None``."""
    if not _INTEGER.fullmatch(text) or len(text) > 20:
        return None
    value = int(text)
    return value if 0 <= value <= MAX_NUMBER else None


def _metadata_int(metadata: dict[str, str], key: str, source: str) -> int | None:
    if key not in metadata:
        return None
    text = metadata[key].split()[0] if metadata[key].split() else ""
    value = _bounded_int(text)
    if value is None:
        raise InputError(f"must be an integer from 0 to {MAX_NUMBER}", source=source,
                         field=f"<{key}>", value=metadata[key])
    return value


def _node_id(token: str, source: str, number: int, column: str) -> int:
    value = _bounded_int(token)
    if value is None or value == 0:
        raise InputError(f"line {number}: a node number must be an integer from 1 to "
                         f"{MAX_NUMBER}", source=source, field=column, value=token)
    return value


def _number(token: str) -> float:
    """``token`` as a float; a ValueError unless it is a plain ASCII decimal number
    (``float()`` alone would also take ``1_000`` and non-ASCII digits)."""
    if not _NUMBER.fullmatch(token):
        raise ValueError(token)
    return float(token)


def _parse_links(text: str, source: str) -> tuple[dict[str, str], tuple[str, ...], bool,
                                                   list[tuple[int, list[str]]]]:
    """Metadata, column names (and whether a header named them), link rows."""
    metadata: dict[str, str] = {}
    columns: tuple[str, ...] | None = None
    rows: list[tuple[int, list[str]]] = []
    in_metadata = True
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if in_metadata and line.startswith("<"):
            match = _METADATA.match(line)
            key = match.group(1).strip().upper() if match else ""
            if key == "END OF METADATA":
                in_metadata = False
            elif match:
                metadata[key] = match.group(2).strip()
            continue
        in_metadata = False
        if line.startswith("~"):
            if columns is None and not rows:
                names = line[1:].replace(";", " ").split()
                if names:
                    columns = tuple(name.lower() for name in names)
            continue
        body = line.split(";", 1)[0].split()
        if body:
            rows.append((number, body))
    named = columns is not None
    return metadata, columns if columns is not None else DEFAULT_COLUMNS, named, rows


def _column(columns: tuple[str, ...], weight: str, source: str) -> int:
    wanted = weight.strip().lower()
    if wanted in columns[2:]:
        return columns.index(wanted)
    raise InputError(f"unknown TNTP column for the weight; columns: {', '.join(columns[2:])}",
                     source=source, field="weight", value=weight)


def coordinate_file(path: Path) -> Path | None:
    """The sibling node-coordinate file of a network file, if there is one."""
    name = path.name[: -len(TNTP_SUFFIX)].lower()
    wanted = [f"{name}{end}" for end in ("_node.tntp", "_nodes.tntp", "_nodes.geojson",
                                         "_node.geojson")]
    try:
        siblings = {p.name.lower(): p for p in path.parent.iterdir() if p.is_file()}
    except OSError:
        return None
    for candidate in wanted:
        if candidate in siblings:
            return siblings[candidate]
    return None


def _read_node_tntp(path: Path) -> dict[int, tuple[float, float]]:
    source = str(path)
    coords: dict[int, tuple[float, float]] = {}
    for number, raw in enumerate(read_text_file(path).splitlines(), start=1):
        tokens = raw.split(";", 1)[0].split()
        if not tokens or raw.lstrip().startswith("~"):
            continue
        if not coords and not _INTEGER.fullmatch(tokens[0]):
            continue  # the header line: "node X Y ;"
        if len(tokens) < 3:
            raise InputError(f"line {number}: expected 'node x y ;'", source=source,
                             field="node", value=raw.strip())
        node = _node_id(tokens[0], source, number, "node")
        try:
            x, y = _number(tokens[1]), _number(tokens[2])
        except ValueError:
            raise InputError(f"line {number}: node {node}: coordinates must be numbers",
                             source=source, field="x y", value=" ".join(tokens[1:3])) from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise InputError(f"line {number}: node {node}: coordinates must be finite",
                             source=source, field="x y", value=" ".join(tokens[1:3]))
        if node in coords:
            raise InputError(f"line {number}: node listed twice", source=source,
                             field="node", value=node)
        coords[node] = (x, y)
    return coords


def _feature_id(feature: dict[str, Any], source: str, i: int) -> int:
    properties = feature.get("properties") or {}
    lowered = {str(k).lower(): v for k, v in properties.items()} if isinstance(
        properties, dict) else {}
    value = next((lowered[k] for k in _ID_KEYS if k in lowered), feature.get("id"))
    if isinstance(value, str) and _bounded_int(value.strip()) is not None:
        value = _bounded_int(value.strip())
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError("a node Point needs an integer 'id' property", source=source,
                         field=f"features[{i}].properties.id", value=value)
    return value


def _check_lonlat(point: list, node: int, source: str, field: str) -> None:
    """GeoJSON positions are ``[lon, lat]`` degrees (RFC 7946 §3.1.1): a value out of
    range is this file's error, not the mission's that later snaps to it."""
    lon, lat = float(point[0]), float(point[1])
    if not -90 <= lat <= 90:
        raise InputError(f"node {node}: latitude (second value) must be in [-90, 90]",
                         source=source, field=f"{field}[1]", value=point[1])
    if not -180 <= lon <= 180:
        raise InputError(f"node {node}: longitude (first value) must be in [-180, 180]",
                         source=source, field=f"{field}[0]", value=point[0])


def _read_node_geojson(path: Path) -> dict[int, tuple[float, float]]:
    source = str(path)
    data = read_json_file(path)
    features = data.get("features") if isinstance(data, dict) else None
    if not isinstance(features, list):
        raise InputError("a GeoJSON FeatureCollection must have a 'features' list",
                         source=source, field="features")
    coords: dict[int, tuple[float, float]] = {}
    for i, feature in enumerate(features):
        geometry = feature.get("geometry") if isinstance(feature, dict) else None
        if not isinstance(geometry, dict) or geometry.get("type") != "Point":
            raise InputError("each feature must be a Point", source=source,
                             field=f"features[{i}].geometry", value=geometry and
                             geometry.get("type"))
        point = geometry.get("coordinates")
        if not (isinstance(point, list) and len(point) >= 2 and all(
                isinstance(c, int | float) and not isinstance(c, bool) and math.isfinite(c)
                for c in point[:2])):
            raise InputError("coordinates must be [lon, lat] numbers", source=source,
                             field=f"features[{i}].geometry.coordinates", value=point)
        node = _feature_id(feature, source, i)
        _check_lonlat(point, node, source, f"features[{i}].geometry.coordinates")
        if node in coords:
            raise InputError("node listed twice", source=source,
                             field=f"features[{i}].properties.id", value=node)
        coords[node] = (float(point[0]), float(point[1]))
    return coords


def _positions(nodes: list[int], declared: int | None,
               path: Path | None) -> tuple[np.ndarray | None, bool, dict]:
    """Positions of ``nodes`` (the link ends) from the coordinate file, if any.

    A coordinate file may also list nodes the header declares but no link touches:
    they are not part of the graph, so their coordinates are skipped.
    """
    if path is None:
        return None, False, {}
    geojson = path.name.lower().endswith(".geojson")
    coords = _read_node_geojson(path) if geojson else _read_node_tntp(path)
    known = set(nodes)
    for node in coords:
        if node not in known and not (declared is not None and 1 <= node <= declared):
            raise InputError("the network has no such node", source=str(path), field="node",
                             value=node)
    for node in nodes:
        if node not in coords:
            raise InputError("a node of the network has no coordinates", source=str(path),
                             field="node", value=node)
    positions = np.array([coords[v] for v in nodes], dtype=np.float64)
    geographic = geojson or lonlat_in_range(positions)
    kind = "lon/lat" if geographic else "planar"
    return positions, geographic, {"coordinates": f"{path.name} ({kind})"}


def _network_nodes(edges: list[tuple[int, int, float]], count: int | None,
                   source: str) -> list[int]:
    """The nodes of the graph: the ends of the links read, never the header's count.

    ``<NUMBER OF NODES>`` is only checked against the links (no link may name a node
    above it); sizing the graph from it would let a one-line header claim millions of
    nodes.  Declared nodes that no link touches cannot lie on any path, so they are
    left out (the stats count them).
    """
    ends = sorted({u for u, _, _ in edges} | {v for _, v, _ in edges})
    if not ends:
        raise InputError("the network has no links (an empty or zero-node network)",
                         source=source, field="links",
                         value=None if count is None else f"<NUMBER OF NODES> {count}")
    if count is not None and ends[-1] > count:
        raise InputError(f"a link names node {ends[-1]}", source=source,
                         field="<NUMBER OF NODES>", value=count)
    return ends


def read_tntp_map(path: str | Path, weight: str | None = None,
                  directed: bool | None = None) -> MapGraph:
    """Read a TNTP network (and its node coordinates when present) as a MapGraph."""
    path = Path(path)
    source = str(path)
    metadata, columns, named, rows = _parse_links(read_text_file(path), source)
    name = DEFAULT_WEIGHT if weight is None else weight
    col = _column(columns, name, source)
    edges: list[tuple[int, int, float]] = []
    for number, tokens in rows:
        if len(tokens) != len(columns):
            raise InputError(f"line {number}: expected {len(columns)} columns "
                             f"({' '.join(columns)}), found {len(tokens)}", source=source,
                             field="links", value=" ".join(tokens))
        u = _node_id(tokens[0], source, number, columns[0])
        v = _node_id(tokens[1], source, number, columns[1])
        try:
            cost = _number(tokens[col])
        except ValueError:
            raise InputError(f"line {number}: link {u}-{v}: not a number", source=source,
                             field=columns[col], value=tokens[col]) from None
        if not math.isfinite(cost) or cost < 0:
            raise InputError(f"line {number}: link {u}-{v}: must be finite and >= 0",
                             source=source, field=columns[col], value=tokens[col])
        edges.append((u, v, cost))
    links = _metadata_int(metadata, "NUMBER OF LINKS", source)
    if links is not None and links != len(edges):
        raise InputError(f"the file holds {len(edges)} links (truncated or edited?)",
                         source=source, field="<NUMBER OF LINKS>", value=links)
    count = _metadata_int(metadata, "NUMBER OF NODES", source)
    nodes = _network_nodes(edges, count, source)
    first_thru = _metadata_int(metadata, "FIRST THRU NODE", source)
    no_through = [v for v in nodes if first_thru is not None and v < first_thru]
    coords_path = coordinate_file(path)
    positions, geographic, coord_stats = _positions(nodes, count, coords_path)
    stats: dict[str, Any] = {"format": "tntp", "columns": list(columns),
                             "header": "from the file" if named else "TNTP default",
                             "zones": _metadata_int(metadata, "NUMBER OF ZONES", source),
                             "first_thru_node": first_thru, "no_through": len(no_through),
                             **coord_stats}
    if count is not None and count > len(nodes):
        stats["nodes_declared"] = count
        stats["nodes_without_links"] = count - len(nodes)
    if weight is None:
        stats["weight_default"] = f"'{DEFAULT_WEIGHT}' (the TNTP default)"
    return build_map(nodes, edges, file_directed=True, directed=directed, positions=positions,
                     source=source, weight=columns[col], stats=stats, geographic=geographic,
                     no_through=no_through)
