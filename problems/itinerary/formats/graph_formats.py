"""Reading and writing graph files: node-link JSON, GraphML and edge lists.

Files are parsed as data only: JSON with :mod:`json`, GraphML with networkx's
reader (ElementTree), edge lists line by line; nothing is evaluated or unpickled.
Every problem in a file raises :class:`~maneuver.errors.InputError` naming the
file, the field (or line) and the offending value, so the CLI can print one line
(ARCHITECTURE.md, "Rules of the house").

Formats, by extension:

``.json``
    networkx node-link JSON: ``{"directed": bool, "nodes": [{"id": ..., "pos":
    [x, y]}], "edges": [{"source": u, "target": v, "weight": w}]}``; the older key
    ``"links"`` is accepted for ``"edges"``.
``.graphml``
    GraphML with a numeric edge attribute ``weight`` (or the one ``weight=`` names);
    node attributes ``x``/``y`` become positions; ``id_type="int"`` marks ids that
    are integers (GraphML ids are strings).  OSMnx files (string-typed attributes,
    ``length`` as the default cost, OSM ids as ints) are read too.
``.osm``, ``.osm.bz2``, ``.xml``, ``*_net.tntp``
    Road maps: OSM XML through OSMnx, TNTP networks; see
    :mod:`maneuver.problems.itinerary.maps`.
``.edgelist``, ``.txt``, ``.csv``
    One ``u v weight`` per line, separated by whitespace or commas; ``#`` starts a
    comment; a line with a single field declares a node (isolated nodes, node
    order).  Ids that look like integers become ints.  No direction is stored: pass
    ``directed=True`` to :func:`~maneuver.problems.itinerary.maps.loading.read_graph`
    for a directed list.

Instance files are ``{"start": id, "dest": id, "mandatory": [ids]}`` (plus an
optional ``"name"``) for a graph given separately; a mission file is one object that
also holds the graph: ``{"graph": <node-link>, "start", "dest", "mandatory"}``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary.formats.json_files import (
    format_json,
    read_text_file,
    write_text_file,
)
from maneuver.problems.itinerary.model import Graph, NodeId

JSON_SUFFIXES = (".json",)
GRAPHML_SUFFIXES = (".graphml",)
EDGE_LIST_SUFFIXES = (".edgelist", ".txt", ".csv")

_INT_PATTERN = re.compile(r"[+-]?\d+")


def weight_for_output(weight: float) -> int | float:
    """Integral weights are written as ints (``12`` rather than ``12.0``)."""
    return int(weight) if float(weight).is_integer() and abs(weight) < 2**53 else float(weight)


# -- node-link JSON ---------------------------------------------------------------------------

def parse_node_id(value: Any, source: str | None, field: str) -> NodeId:
    if isinstance(value, bool) or not isinstance(value, int | str):
        raise InputError("a node id must be an integer or a string", source=source,
                         field=field, value=value)
    return value


def _finite_number(value: Any) -> bool:
    """A JSON number (not a bool) that fits a finite float."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


def _list_field(data: dict[str, Any], key: str, source: str | None, field: str) -> list[Any]:
    value = data[key]
    if not isinstance(value, list):
        raise InputError("must be a list", source=source, field=field, value=shorten(value))
    return value


def shorten(value: Any) -> Any:
    """Keep error messages one line: long values are cut."""
    text = repr(value)
    return value if len(text) <= 80 else text[:77] + "..."


def _reoriented(edges: list[tuple[NodeId, NodeId, Any]], file_directed: bool,
                directed: bool) -> list[tuple[NodeId, NodeId, Any]]:
    """Reading an undirected file as directed gives both arcs of each edge."""
    if directed and not file_directed:
        return edges + [(v, u, w) for u, v, w in edges]
    return edges


def graph_from_node_link(data: Any, source: str | None = None, directed: bool | None = None,
                         prefix: str = "") -> Graph:
    """Build a :class:`Graph` from node-link data (already parsed JSON).

    ``directed`` overrides the data's own ``"directed"`` flag: reading a directed graph
    as undirected keeps the cheaper of two opposite arcs.  ``prefix`` is prepended to
    field names in errors (``"graph."`` inside a mission file).

    Data as JSON gives it (plain ints and strings as ids, plain numbers as weights and
    positions) is read a column at a time (:func:`_node_link_columns`): a road map has
    hundreds of thousands of edges, and ``maneuver solve`` reads them within its time
    limit.  Any item the column reading cannot vouch for sends the whole graph through
    :func:`_checked_node_link`, item by item, which names the first fault (file, field,
    value); both accept the same data and build the same graph.
    """
    file_directed, edge_key = _node_link_header(data, source, prefix)
    target_directed = file_directed if directed is None else directed
    try:
        ids, positions, tails, heads, weights = _node_link_columns(data["nodes"],
                                                                   data[edge_key])
    except _NotPlain:
        return _checked_node_link(data, source, prefix, edge_key, file_directed,
                                  target_directed)
    if target_directed and not file_directed:  # both arcs of each edge, as _reoriented
        tails, heads = np.concatenate([tails, heads]), np.concatenate([heads, tails])
        weights = np.concatenate([weights, weights])
    return Graph(ids, tails, heads, weights, directed=target_directed, positions=positions,
                 source=source)


def _node_link_header(data: Any, source: str | None, prefix: str) -> tuple[bool, str]:
    """The file's ``directed`` flag and the key of its edge list (``edges``/``links``)."""
    if not isinstance(data, dict):
        raise InputError("a graph must be a JSON object in node-link form", source=source,
                         field=prefix.rstrip(".") or None, value=shorten(data))
    file_directed = data.get("directed", False)
    if not isinstance(file_directed, bool):
        raise InputError("must be true or false", source=source, field=f"{prefix}directed",
                         value=file_directed)
    if "nodes" not in data:
        hint = " (this looks like a mission file: read it with read_mission)" if (
            "graph" in data and "start" in data) else ""
        raise InputError(f"missing field{hint}", source=source, field=f"{prefix}nodes")
    if "edges" in data and "links" in data:
        raise InputError("give either 'edges' or 'links', not both", source=source,
                         field=f"{prefix}edges")
    edge_key = "links" if "links" in data else "edges"
    if edge_key not in data:
        raise InputError("missing field", source=source, field=f"{prefix}edges")
    return file_directed, edge_key


class _NotPlain(Exception):
    """An item the column reading cannot vouch for: the checked reader takes over."""


_ID_TYPES = frozenset({int, str})
_NUMBER_TYPES = frozenset({int, float})
#: Node ids, positions (or ``None``), edge tail and head indices, edge weights.
_Columns = tuple[list[NodeId], np.ndarray | None, np.ndarray, np.ndarray, np.ndarray]


def _types(items: list[Any]) -> set[type]:
    """The exact types in ``items`` (a ``bool`` is not an ``int`` here)."""
    return set(map(type, items))


def _node_link_columns(nodes: Any, edges: Any) -> _Columns:
    """Node ids, positions (``None``: none given) and the edges' tail and head indices
    and float weights of plainly valid node-link lists; :class:`_NotPlain` at the first
    doubt (a missing key, a bool, a duplicate id, an unknown node, a negative weight...).

    Types are checked per column (the set of the types present), conversions and range
    checks run in numpy; the only per-edge Python work left is the id -> index lookup.
    """
    if type(nodes) is not list or type(edges) is not list \
            or not _types(nodes) <= {dict} or not _types(edges) <= {dict}:
        raise _NotPlain
    try:
        ids = [item["id"] for item in nodes]
        sources = [item["source"] for item in edges]
        targets = [item["target"] for item in edges]
        raw_weights = [item["weight"] for item in edges]
    except KeyError:
        raise _NotPlain from None
    if not (_types(ids) <= _ID_TYPES and _types(sources) <= _ID_TYPES
            and _types(targets) <= _ID_TYPES and _types(raw_weights) <= _NUMBER_TYPES):
        raise _NotPlain
    index = dict(zip(ids, range(len(ids)), strict=True))
    if len(index) != len(ids):
        raise _NotPlain  # a duplicate id
    try:
        tails = np.fromiter(map(index.__getitem__, sources), np.int64, len(sources))
        heads = np.fromiter(map(index.__getitem__, targets), np.int64, len(targets))
        weights = np.array(raw_weights, dtype=np.float64)  # an int past float: Overflow
    except (KeyError, OverflowError):
        raise _NotPlain from None
    if not np.isfinite(weights).all() or (weights < 0).any():
        raise _NotPlain
    return ids, _node_positions(nodes), tails, heads, weights


def _node_positions(nodes: list[dict[str, Any]]) -> np.ndarray | None:
    """The ``n x 2`` positions when every node has a plain ``[x, y]`` of finite numbers,
    ``None`` when none has one; :class:`_NotPlain` otherwise."""
    given = [item.get("pos") for item in nodes]
    missing = given.count(None)
    if missing == len(given):
        return None
    if missing or _types(given) != {list} or set(map(len, given)) != {2} \
            or not _types([c for pair in given for c in pair]) <= _NUMBER_TYPES:
        raise _NotPlain
    try:
        positions = np.array(given, dtype=np.float64)
    except OverflowError:
        raise _NotPlain from None
    if not np.isfinite(positions).all():
        raise _NotPlain
    return positions


def _checked_node_link(data: dict[str, Any], source: str | None, prefix: str, edge_key: str,
                       file_directed: bool, target_directed: bool) -> Graph:
    """:func:`graph_from_node_link` item by item, naming the first fault met (the nodes,
    then each edge's fields, then the edges' unknown endpoints) with its field
    (``edges[40000].weight``) and value."""
    nodes = []
    positions = []
    for i, item in enumerate(_list_field(data, "nodes", source, f"{prefix}nodes")):
        field = f"{prefix}nodes[{i}]"
        if not isinstance(item, dict) or "id" not in item:
            raise InputError("a node must be an object with an 'id'", source=source,
                             field=field, value=shorten(item))
        nodes.append(parse_node_id(item["id"], source, f"{field}.id"))
        pos = item.get("pos")
        if pos is not None and not (isinstance(pos, list) and len(pos) == 2
                                    and all(_finite_number(c) for c in pos)):
            raise InputError("pos must be [x, y] numbers", source=source, field=f"{field}.pos",
                             value=shorten(pos))
        positions.append(pos)
    has_pos = [p is not None for p in positions]
    if any(has_pos) and not all(has_pos):
        missing = nodes[has_pos.index(False)]
        raise InputError("pos must be given on every node or on none", source=source,
                         field=f"{prefix}nodes", value=missing)
    edges = []
    for i, item in enumerate(_list_field(data, edge_key, source, f"{prefix}{edge_key}")):
        field = f"{prefix}{edge_key}[{i}]"
        if not isinstance(item, dict):
            raise InputError("an edge must be an object", source=source, field=field,
                             value=shorten(item))
        for key in ("source", "target", "weight"):
            if key not in item:
                raise InputError(f"missing field '{key}'", source=source, field=field)
        u = parse_node_id(item["source"], source, f"{field}.source")
        v = parse_node_id(item["target"], source, f"{field}.target")
        weight = item["weight"]
        if not _finite_number(weight) or weight < 0:
            raise InputError(f"edge {u!r}-{v!r}: weight must be a finite number >= 0",
                             source=source, field=f"{field}.weight", value=weight)
        edges.append((u, v, weight))
    known = set(nodes)
    for i, (u, v, _) in enumerate(edges):
        for key, end in (("source", u), ("target", v)):
            if end not in known:
                raise InputError("edge names an unknown node", source=source,
                                 field=f"{prefix}{edge_key}[{i}].{key}", value=end)
    return Graph.from_edges(nodes, _reoriented(edges, file_directed, target_directed),
                            directed=target_directed,
                            positions=positions if all(has_pos) and nodes else None,
                            source=source)


def graph_to_node_link(graph: Graph) -> dict[str, Any]:
    """Node-link data of ``graph`` (networkx 3.4+ layout, key ``"edges"``)."""
    if graph.positions is None:
        nodes = [{"id": v} for v in graph.node_ids]
    else:
        nodes = [{"id": v, "pos": [float(x), float(y)]}
                 for v, (x, y) in zip(graph.node_ids, graph.positions, strict=True)]
    ids = graph.node_ids
    edges = [{"source": ids[t], "target": ids[h], "weight": weight_for_output(w)}
             for t, h, w in zip(graph.edge_tails.tolist(), graph.edge_heads.tolist(),
                                graph.edge_weights.tolist(), strict=True)]
    return {"directed": graph.directed, "multigraph": False, "graph": {}, "nodes": nodes,
            "edges": edges}


# -- edge lists ---------------------------------------------------------------------------

def _edge_list_id(token: str) -> NodeId:
    return int(token) if _INT_PATTERN.fullmatch(token) else token


def read_edge_list(path: Path, directed: bool) -> Graph:
    source = str(path)
    nodes: list[NodeId] = []
    known: set[NodeId] = set()
    edges: list[tuple[NodeId, NodeId, float]] = []

    def declare(node: NodeId) -> None:
        if node not in known:
            known.add(node)
            nodes.append(node)

    for number, raw in enumerate(read_text_file(path).splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        tokens = [t.strip() for t in line.split(",")] if "," in line else line.split()
        if any(not t for t in tokens) or len(tokens) not in (1, 3):
            raise InputError(f"line {number}: expected 'u v weight' (or a single node id), "
                             f"found {len(tokens)} field(s)", source=source, field="edges",
                             value=raw.strip())
        if len(tokens) == 1:
            declare(_edge_list_id(tokens[0]))
            continue
        u, v = _edge_list_id(tokens[0]), _edge_list_id(tokens[1])
        try:
            weight = float(tokens[2])
        except ValueError:
            raise InputError(f"line {number}: weight is not a number", source=source,
                             field="weight", value=tokens[2]) from None
        if not math.isfinite(weight) or weight < 0:
            raise InputError(f"line {number}: weight must be finite and >= 0", source=source,
                             field="weight", value=tokens[2])
        declare(u)
        declare(v)
        edges.append((u, v, weight))
    return Graph.from_edges(nodes, edges, directed=directed, source=source)


def _write_edge_list(graph: Graph, path: Path) -> None:
    separator = "," if path.suffix.lower() == ".csv" else " "
    for node in graph.node_ids:
        text = str(node)
        if isinstance(node, str) and (not text or _INT_PATTERN.fullmatch(text) or any(
                c.isspace() or c in ",#" for c in text)):
            raise InputError("this node id cannot be written to an edge list (it is empty, "
                             "looks like an integer, or holds a space, ',' or '#'); use "
                             "JSON", source=str(path), field="nodes", value=node)
    kind = "directed" if graph.directed else "undirected"
    lines = [f"# maneuver edge list ({kind}): node ids, then 'u{separator}v{separator}weight'"]
    lines += [str(node) for node in graph.node_ids]
    ids = graph.node_ids
    lines += [separator.join((str(ids[t]), str(ids[h]), repr(weight_for_output(w))))
              for t, h, w in zip(graph.edge_tails.tolist(), graph.edge_heads.tolist(),
                                 graph.edge_weights.tolist(), strict=True)]
    write_text_file(path, "\n".join(lines) + "\n")


# -- GraphML ------------------------------------------------------------------------------

def _write_graphml(graph: Graph, path: Path) -> None:
    import networkx as nx  # here only: reading a node-link file needs no networkx

    out: nx.Graph = nx.DiGraph() if graph.directed else nx.Graph()
    names = [str(v) for v in graph.node_ids]
    if len(set(names)) != len(names):
        raise InputError("GraphML ids are strings: this graph has an integer and a string "
                         "node with the same text; use JSON", source=str(path), field="nodes")
    for i, node in enumerate(graph.node_ids):
        attrs: dict[str, Any] = {"id_type": "int" if isinstance(node, int) else "str"}
        if graph.positions is not None:
            attrs["x"] = float(graph.positions[i, 0])
            attrs["y"] = float(graph.positions[i, 1])
        out.add_node(names[i], **attrs)
    out.add_weighted_edges_from(
        (names[t], names[h], float(w))
        for t, h, w in zip(graph.edge_tails.tolist(), graph.edge_heads.tolist(),
                           graph.edge_weights.tolist(), strict=True))
    try:
        nx.write_graphml(out, path)
    except OSError as error:
        raise InputError(f"cannot write file: {error.strerror or error}",
                         source=str(path)) from None


# -- graphs -------------------------------------------------------------------------------

def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    known = JSON_SUFFIXES + GRAPHML_SUFFIXES + EDGE_LIST_SUFFIXES
    if suffix not in known:
        raise InputError(f"unknown graph file extension; known: {', '.join(known)}",
                         source=str(path), value=path.suffix or "(none)")
    return suffix


def write_graph(graph: Graph, path: str | Path) -> None:
    """Write ``graph`` in the format its extension names (edge lists drop positions)."""
    path = Path(path)
    suffix = _suffix(path)
    if suffix in JSON_SUFFIXES:
        write_text_file(path, format_json(graph_to_node_link(graph)))
    elif suffix in GRAPHML_SUFFIXES:
        _write_graphml(graph, path)
    else:
        _write_edge_list(graph, path)
