"""From a networkx (Multi)(Di)Graph read off a map file to a :class:`MapGraph`.

Shared by the GraphML reader and the OSM XML reader (both end in networkx): the
choice of the cost attribute, the check of every value, positions from ``x``/``y``.

The cost attribute: the one named (``--weight``); without a name, ``weight`` when
every edge has it, else ``length`` for an OSMnx graph (its distance in metres, said
in ``stats["weight_default"]``), else an error listing the numeric edge attributes
that could serve.
"""

from __future__ import annotations

from typing import Any

import networkx as nx
import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary.maps.mapgraph import (
    MapGraph,
    build_map,
    checked_weight,
    number_value,
)
from maneuver.problems.itinerary.model import NodeId

OSMNX_DEFAULT_WEIGHT = "length"
#: Identifiers that parse as numbers but are no cost (left out of the suggestions).
ID_ATTRIBUTES = frozenset({"id", "key", "osmid"})


def numeric_edge_attributes(raw: nx.Graph, *, parse_strings: bool) -> list[str]:
    """Edge attributes whose every present value is a number (candidates for --weight)."""
    found: dict[str, bool] = {}
    for _, _, data in raw.edges(data=True):
        for key, value in data.items():
            if key in ID_ATTRIBUTES:
                continue
            ok = number_value(value, parse_strings=parse_strings) is not None
            found[key] = found.get(key, True) and ok
    return sorted(key for key, ok in found.items() if ok)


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
    numeric = numeric_edge_attributes(raw, parse_strings=parse_strings)
    u, v, _ = next((u, v, d) for u, v, d in edges if "weight" not in d)
    choices = ", ".join(numeric) if numeric else "none"
    raise InputError(f"edge {u!r}-{v!r} has no 'weight' attribute ({lacking} of {len(edges)} "
                     f"edges lack it); name the cost attribute with --weight / weight=; "
                     f"numeric edge attributes present: {choices}",
                     source=source, field="weight")


def positions_of(raw: nx.Graph, relabel: dict[Any, NodeId], source: str) -> np.ndarray | None:
    """``x``/``y`` of every node (strings parsed), or ``None`` when some node lacks them."""
    coords = []
    for node, data in raw.nodes(data=True):
        x, y = data.get("x"), data.get("y")
        if x is None or y is None:
            return None
        pair = []
        for name, value in (("x", x), ("y", y)):
            number = number_value(value, parse_strings=True)
            if number is None or not np.isfinite(number):
                raise InputError(f"node {relabel[node]!r}: attribute {name!r} must be a "
                                 "finite number", source=source, field=name, value=value)
            pair.append(number)
        coords.append(pair)
    return np.array(coords, dtype=np.float64) if coords else None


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
            numeric = ", ".join(numeric_edge_attributes(raw, parse_strings=parse_strings))
            raise InputError(f"edge {relabel[u]!r}-{relabel[v]!r} has no {name!r} attribute "
                             f"(numeric edge attributes present: {numeric or 'none'})",
                             source=source, field=name)
        hint = string_hint if isinstance(data[name], str) else ""
        edges.append((relabel[u], relabel[v],
                      checked_weight(data[name], relabel[u], relabel[v], name, source,
                                     parse_strings=parse_strings, hint=hint)))
    positions = positions_of(raw, relabel, source)
    return build_map([relabel[v] for v in raw.nodes], edges, file_directed=raw.is_directed(),
                     directed=directed, positions=positions, source=source, weight=name,
                     stats={**stats, **chosen}, geographic=geographic and positions is not None)
