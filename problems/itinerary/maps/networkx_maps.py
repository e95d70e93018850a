"""From a networkx (Multi)(Di)Graph read off a map file to a :class:`MapGraph`.

Shared by the GraphML reader and the OSM XML reader (both end in networkx): the
choice of the cost attribute, the check of every value, positions from ``x``/``y``.

The cost attribute: the one named (``--weight``); without a name, ``weight`` when
every edge has it, else ``length`` for an OSMnx graph (its distance in metres, said
in ``stats["weight_default"]``), else an error listing the numeric edge attributes
that could serve.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary.maps.mapgraph import (
    MapGraph,
    build_map,
    checked_weight,
    number_value,
)
from maneuver.problems.itinerary.model import NodeId

if TYPE_CHECKING:  # the graphs come from the readers; their annotations only name it
    import networkx as nx

OSMNX_DEFAULT_WEIGHT = "length"
#: Identifiers that parse as numbers but are no cost (left out of the suggestions).
ID_ATTRIBUTES = frozenset({"id", "key", "osmid"})


def numeric_edge_attributes(raw: nx.Graph, *,
                            parse_strings: bool) -> tuple[list[str], list[str]]:
    """Numeric edge attributes: those every edge has (candidates for --weight), and
    those only some edges have (``--weight`` on them fails on the first edge lacking
    it, so they are named apart)."""
    found: dict[str, bool] = {}
    count: dict[str, int] = {}
    edges = 0
    for _, _, data in raw.edges(data=True):
        edges += 1
        for key, value in data.items():
            if key in ID_ATTRIBUTES:
                continue
            ok = number_value(value, parse_strings=parse_strings) is not None
            found[key] = found.get(key, True) and ok
            count[key] = count.get(key, 0) + 1
    numeric = sorted(key for key, ok in found.items() if ok)
    return ([key for key in numeric if count[key] == edges],
            [key for key in numeric if count[key] < edges])


def describe_numeric(raw: nx.Graph, *, parse_strings: bool) -> str:
    """``numeric edge attributes present: a, b`` (and those on some edges only)."""
    every, some = numeric_edge_attributes(raw, parse_strings=parse_strings)
    text = f"numeric edge attributes present: {', '.join(every) or 'none'}"
    if some:
        text += f"; on some edges only: {', '.join(some)}"
    return text


def choose_weight(raw: nx.Graph, weight: str | None, *, osmnx: bool, parse_strings: bool,
                  source: str) -> tuple[str, dict[str, Any]]:
    """The attribute to use as the cost, and what to say about a default."""
    if weight is not None:
        if not isinstance(weight, str) or not weight:
            raise InputError("the weight attribute must be a non-empty name", source=source,
                             field="weight", value=weight)
        return weight, {}
    edges = list(raw.edges(data=True))
    lacking = sum(1 for _, _, data in edges if "weight" not in data)
    if not lacking:
        return "weight", {}
    if osmnx and all(OSMNX_DEFAULT_WEIGHT in data for _, _, data in edges):
        return OSMNX_DEFAULT_WEIGHT, {
            "weight_default": f"'{OSMNX_DEFAULT_WEIGHT}' (an OSMnx graph; {lacking} of "
                              f"{len(edges)} edges have no 'weight')",
            "edges_without_weight": lacking}
    u, v, _ = next((u, v, d) for u, v, d in edges if "weight" not in d)
    raise InputError(f"edge {u!r}-{v!r} has no 'weight' attribute ({lacking} of {len(edges)} "
                     f"edges lack it); name the cost attribute with --weight / weight=; "
                     f"{describe_numeric(raw, parse_strings=parse_strings)}",
                     source=source, field="weight")


def positions_of(raw: nx.Graph, relabel: dict[Any, NodeId],
                 source: str) -> tuple[np.ndarray | None, str | None]:
    """``x``/``y`` of every node (strings parsed), or ``None`` when some node lacks them;
    then also which node lacks what (``"node 'c' has no 'x' (1 of 3 nodes)"``), so a
    later "no node positions" error can say why."""
    coords = []
    lacking: list[tuple[NodeId, str]] = []
    for node, data in raw.nodes(data=True):
        missing = [name for name in ("x", "y") if data.get(name) is None]
        if missing:
            lacking.append((relabel[node], "/".join(repr(name) for name in missing)))
            continue
        pair = []
        for name in ("x", "y"):
            value = data[name]
            number = number_value(value, parse_strings=True)
            if number is None or not np.isfinite(number):
                raise InputError(f"node {relabel[node]!r}: attribute {name!r} must be a "
                                 "finite number", source=source, field=name, value=value)
            pair.append(number)
        coords.append(pair)
    if lacking and coords:
        node, names = lacking[0]
        return None, (f"node {node!r} has no {names} ({len(lacking)} of "
                      f"{len(lacking) + len(coords)} nodes lack positions)")
    if lacking or not coords:
        return None, None
    return np.array(coords, dtype=np.float64), None


def map_from_networkx(raw: nx.Graph, relabel: dict[Any, NodeId], *, source: str,
                      weight: str | None, directed: bool | None, osmnx: bool,
                      parse_strings: bool, geographic: bool, stats: dict[str, Any],
                      string_hint: str = "") -> MapGraph:
    """Check every edge's cost and build the map.

    ``parse_strings``: string values of the cost are parsed as numbers (OSMnx files);
    otherwise a string is refused with ``string_hint`` appended to the message.
    """
    name, chosen = choose_weight(raw, weight, osmnx=osmnx, parse_strings=parse_strings,
                                 source=source)
    edges = []
    for u, v, data in raw.edges(data=True):
        if name not in data:
            raise InputError(f"edge {relabel[u]!r}-{relabel[v]!r} has no {name!r} attribute "
                             f"({describe_numeric(raw, parse_strings=parse_strings)})",
                             source=source, field=name)
        hint = string_hint if isinstance(data[name], str) else ""
        edges.append((relabel[u], relabel[v],
                      checked_weight(data[name], relabel[u], relabel[v], name, source,
                                     parse_strings=parse_strings, hint=hint)))
    positions, partial = positions_of(raw, relabel, source)
    if partial:
        chosen = {**chosen, "positions_missing": partial}
    return build_map([relabel[v] for v in raw.nodes], edges, file_directed=raw.is_directed(),
                     directed=directed, positions=positions, source=source, weight=name,
                     stats={**stats, **chosen}, geographic=geographic and positions is not None)
