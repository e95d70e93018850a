"""An elevation model as a map: ``read_map("dem.tif")`` and ``maneuver import DEM.tif``.

:func:`read_dem_map` reads the raster (:mod:`.elevation`), builds the lattice or the
sampled graph (:mod:`.graphs`), leaves out the edges steeper than ``max_slope``
and prices the others with the cost model (:mod:`.costs`).  The result is a
:class:`~maneuver.problems.itinerary.maps.MapGraph` like any road map's: lon/lat
positions (snapping measures metres), the cost as the weight, and the terrain
facts beside it (``node_data["elevation"]``; ``edge_data`` ``length``, ``gain``,
``loss``, ``max_slope``), which the node-link file keeps (:func:`terrain_node_link`)
and reading it gives back (:func:`terrain_data_from_node_link`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary.formats.json_files import EncodedItems
from maneuver.problems.itinerary.maps.mapgraph import WIDTH_TAG, MapGraph
from maneuver.problems.itinerary.model import Graph
from maneuver.problems.itinerary.terrain.costs import Vehicle, check_cost
from maneuver.problems.itinerary.terrain.elevation import read_elevation
from maneuver.problems.itinerary.terrain.graphs import (
    TerrainEdges,
    lattice_edges,
    sampled_edges,
)

#: Edge facts a terrain map keeps beside the cost, and their decimals (what a survey
#: can tell: millimetres); the map holds them rounded, so that its file says the same.
EDGE_FACTS = {"length": 3, "gain": 3, "loss": 3, "max_slope": 4}
NODE_FACTS = {"elevation": 3}
#: Decimals of a cost (millimetres, milliseconds, joules) and of a lon/lat position
#: (1e-7 degree: about a centimetre).
COST_DECIMALS = 3
POSITION_DECIMALS = 7
#: The key of a node-link file's ``"graph"`` object that describes the terrain.
META_TERRAIN = "terrain"


def check_max_slope(value: Any, source: str | None = None) -> float | None:
    """``--max-slope`` in degrees (``None``: every slope allowed)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or \
            not 0 < float(value) <= 90:
        raise InputError("expected a slope in degrees, in (0, 90]", source=source,
                         field="max_slope", value=value)
    return float(value)


def read_dem_map(path: str | Path, weight: str | None = None, directed: bool | None = None,
                 *, step: int = 1, nodes: int | None = None, seed: int = 0,
                 max_slope: float | None = None, bbox: Any = None,
                 vehicle: Vehicle | None = None, show_progress: bool = False) -> MapGraph:
    """A GeoTIFF elevation model as a map (module docstring).

    ``weight`` names the cost model (``length`` (default), ``time``, ``energy``);
    ``nodes``: a sampled graph of that many points instead of the lattice of every
    ``step``-th cell; ``directed`` may only confirm what the cost gives (energy is
    directed, the other two are not).
    """
    source = str(path)
    cost = check_cost(weight or "length", source)
    limit = check_max_slope(max_slope, source)
    is_directed = cost == "energy"
    if directed is not None and directed != is_directed:
        raise InputError(f"a {cost} graph is {'directed' if is_directed else 'undirected'}"
                         " (energy depends on the direction, length and time do not)",
                         source=source, field="directed", value=directed)
    model = read_elevation(path, bbox)
    vehicle = vehicle or Vehicle()
    if nodes is None:
        edges = lattice_edges(model, step, vehicle, show_progress=show_progress)
    else:
        edges = sampled_edges(model, nodes, seed, vehicle)
    stats = {"format": "elevation model (GeoTIFF)", "crs": model.crs,
             "raster": list(model.shape), "cell_size_m": round(model.cell_size_m(), 3),
             **edges.layout, "cost": cost, "max_slope": limit}
    return terrain_map(edges, cost, limit, source, stats)


def terrain_map(edges: TerrainEdges, cost: str, max_slope: float | None, source: str,
                stats: dict[str, Any]) -> MapGraph:
    """The :class:`MapGraph` of ``edges`` priced by ``cost``, edges steeper than
    ``max_slope`` left out."""
    facts = edges.facts
    keep = np.ones(len(edges.tails), dtype=bool)
    if max_slope is not None:
        keep = facts["max_slope"] <= max_slope
    tails, heads = edges.tails[keep], edges.heads[keep]
    kept = {key: value[keep] for key, value in facts.items()}
    n = len(edges.node_ids)
    if cost == "energy":
        arc_tails = np.concatenate([tails, heads])
        arc_heads = np.concatenate([heads, tails])
        weights = np.concatenate([kept["energy"], kept["energy_reverse"]])
        data = {key: np.concatenate([kept[key], kept[key]]) for key in EDGE_FACTS}
        data["gain"] = np.concatenate([kept["gain"], kept["loss"]])
        data["loss"] = np.concatenate([kept["loss"], kept["gain"]])
    else:
        arc_tails, arc_heads, weights = tails, heads, kept[cost]
        data = {key: kept[key] for key in EDGE_FACTS}
    graph = Graph(edges.node_ids, arc_tails, arc_heads, np.round(weights, COST_DECIMALS),
                  directed=cost == "energy",
                  positions=np.round(edges.lonlat, POSITION_DECIMALS), source=source)
    order = np.argsort(arc_tails * n + arc_heads, kind="stable")
    if len(order) != graph.m:
        raise ValueError("terrain edges must be unique pairs without self loops")
    edge_data = {key: np.round(value[order], EDGE_FACTS[key]) for key, value in data.items()}
    full = {**stats, "nodes": graph.n, "edges": graph.m, "directed": graph.directed,
            "weight": cost, **edges.dropped,
            "edges_too_steep": int((~keep).sum())}
    return MapGraph(graph=graph, weight=cost, stats=full, geographic=True,
                    node_data={"elevation": np.round(edges.elevation, NODE_FACTS["elevation"])},
                    edge_data=edge_data)


def terrain_node_link(road: MapGraph, data: dict[str, Any]) -> dict[str, Any]:
    """``data`` (the node-link header of ``road``) with its nodes and edges written in one
    pass each, the terrain facts beside the weight (a lattice has half a million edges:
    the one pass is most of an import's time saved).

    A fact an item lacks is left out of it rather than written as a placeholder: an
    OSM tag that is ``""`` (the way has none), a number that is NaN (a width not
    given, the slope of an edge without an elevation profile).  Reading the file back
    (:func:`terrain_data_from_node_link`) gives them back as ``""`` and NaN.
    """
    graph = road.graph
    plain = _plain_rows(road)
    if plain is not None:
        return {**data, "nodes": plain[0], "edges": plain[1]}
    graph = road.graph
    ids = graph.node_ids
    positions = graph.positions.tolist() if graph.positions is not None else None
    nodes: list[dict[str, Any]] = [{"id": node} for node in ids]
    if positions is not None:
        for item, pos in zip(nodes, positions, strict=True):
            item["pos"] = pos
    _put_columns(nodes, {key: road.node_data[key] for key in NODE_FACTS
                         if key in road.node_data})
    dense = {key: road.edge_data[key] for key in EDGE_FACTS if key in road.edge_data
             and np.isfinite(road.edge_data[key]).all()}
    columns = [column.tolist() for column in dense.values()]
    names = ("source", "target", "weight", *dense)
    tails = [ids[t] for t in graph.edge_tails.tolist()]
    heads = [ids[h] for h in graph.edge_heads.tolist()]
    edges = [dict(zip(names, row, strict=True))
             for row in zip(tails, heads, graph.edge_weights.tolist(), *columns, strict=True)]
    _put_columns(edges, {key: value for key, value in road.edge_data.items()
                         if key not in dense})
    return {**data, "nodes": nodes, "edges": edges}


def _plain_rows(road: MapGraph) -> tuple[EncodedItems, EncodedItems] | None:
    """The node and edge lines of a terrain whose ids are ints and whose facts are all
    finite numbers (an elevation model's lattice or sampled graph), by one ``%``
    template each (``%r`` of a float is the JSON number ``json`` writes); ``None``
    when an item needs the encoder (string ids, OSM tags, missing facts)."""
    graph = road.graph
    ids = graph.node_ids
    node_keys = [key for key in NODE_FACTS if key in road.node_data]
    edge_keys = [key for key in EDGE_FACTS if key in road.edge_data]
    if graph.positions is None or set(road.edge_data) - set(edge_keys) \
            or set(map(type, ids)) != {int} \
            or not all(np.isfinite(road.node_data[key]).all() for key in node_keys) \
            or not all(np.isfinite(road.edge_data[key]).all() for key in edge_keys):
        return None
    node_template = '{"id": %d, "pos": [%r, %r]' + "".join(
        f', "{key}": %r' for key in node_keys) + "}"
    id_array = np.asarray(ids, dtype=np.int64)
    nodes = EncodedItems(_lines(node_template, [
        id_array, graph.positions[:, 0], graph.positions[:, 1],
        *(road.node_data[key] for key in node_keys)]), graph.n)
    edge_template = '{"source": %d, "target": %d, "weight": %r' + "".join(
        f', "{key}": %r' for key in edge_keys) + "}"
    edges = EncodedItems(_lines(edge_template, [
        id_array[graph.edge_tails], id_array[graph.edge_heads], graph.edge_weights,
        *(road.edge_data[key] for key in edge_keys)]), graph.m)
    return nodes, edges


#: Rows encoded per chunk by :func:`_lines`.
LINE_CHUNK = 65_536


def _lines(template: str, columns: list[np.ndarray]) -> Iterator[str]:
    """``template % row`` for the rows of ``columns``, a chunk at a time (Python ints and
    floats of a chunk only, never of the whole terrain)."""
    count = len(columns[0])
    for low in range(0, count, LINE_CHUNK):
        rows = zip(*(column[low:low + LINE_CHUNK].tolist() for column in columns),
                   strict=True)
        yield from map(template.__mod__, rows)


def _put_columns(items: list[dict[str, Any]], columns: dict[str, np.ndarray]) -> None:
    """Each column's value on its item, where the value is present (a non-empty string,
    a finite number)."""
    for key, column in columns.items():
        if column.dtype == object:
            for item, value in zip(items, column.tolist(), strict=True):
                if isinstance(value, str) and value:
                    item[key] = value
        else:
            for item, value in zip(items, column.tolist(), strict=True):
                if math.isfinite(value):
                    item[key] = value


def terrain_data_from_node_link(data: dict[str, Any], graph: Graph,
                                source: str) -> tuple[dict[str, np.ndarray],
                                                      dict[str, np.ndarray]]:
    """The terrain facts of a node-link file ``maneuver import`` wrote, in ``graph``'s
    node and canonical edge order.

    An elevation model's file gives every fact on every item.  An OSM map's (its
    ``graph.terrain`` lists ``edge_tags``) gives each tag where the way has it (``""``
    or NaN elsewhere) and, with a DEM beside it (``graph.terrain.dem``), the profile
    facts where the edge has a profile (NaN elsewhere: docs/file-formats.md).
    """
    meta = data.get("graph") if isinstance(data.get("graph"), dict) else {}
    terrain = meta.get(META_TERRAIN) if isinstance(meta.get(META_TERRAIN), dict) else {}
    tags = terrain.get("edge_tags")
    osm = isinstance(tags, list)
    profiled = not osm or "dem" in terrain
    node_data: dict[str, np.ndarray] = {}
    edge_data: dict[str, np.ndarray] = {}
    nodes = data.get("nodes", [])
    key_name = "links" if "links" in data else "edges"
    edges = data.get(key_name, [])
    if profiled:
        for key in NODE_FACTS:
            node_data[key] = _fact_column(nodes, key, source, "nodes", osm)
    n = graph.n
    index = graph.index
    tails = np.fromiter((index[item["source"]] for item in edges), np.int64, len(edges))
    heads = np.fromiter((index[item["target"]] for item in edges), np.int64, len(edges))
    if not graph.directed:
        swap = tails > heads
        tails, heads = np.where(swap, heads, tails), np.where(swap, tails, heads)
    else:
        swap = np.zeros(len(edges), dtype=bool)
    order = np.argsort(tails * n + heads, kind="stable")
    if len(order) != graph.m:
        raise InputError("a terrain file holds one edge per pair of nodes", source=source,
                         field=key_name)
    if profiled:
        for key in EDGE_FACTS:
            edge_data[key] = _fact_column(edges, key, source, key_name, osm)[order]
        gain, loss = edge_data["gain"], edge_data["loss"]
        flipped = swap[order]
        edge_data["gain"] = np.where(flipped, loss, gain)
        edge_data["loss"] = np.where(flipped, gain, loss)
    for key in tags if osm else []:
        edge_data[str(key)] = _tag_column(edges, str(key), source, key_name)[order]
    return node_data, edge_data


def _fact_column(items: list[Any], key: str, source: str, field: str,
                 optional: bool) -> np.ndarray:
    """:func:`_column`; with ``optional``, an item without the number (or with
    ``null``) gives NaN."""
    if not optional:
        return _column(items, key, source, field)
    values = np.full(len(items), np.nan)
    for i, item in enumerate(items):
        value = item.get(key) if isinstance(item, dict) else None
        if value is None:
            continue
        if type(value) not in (int, float) or not np.isfinite(value):
            raise InputError("expected a finite number (or no value)", source=source,
                             field=f"{field}[{i}].{key}", value=value)
        values[i] = value
    return values


def _tag_column(items: list[Any], key: str, source: str, field: str) -> np.ndarray:
    """An OSM tag of every edge: a string (``""`` where absent), or the width in metres
    (NaN where absent); another value is an InputError naming the edge."""
    if key == WIDTH_TAG:
        return _fact_column(items, key, source, field, True)
    column = np.empty(len(items), dtype=object)
    for i, item in enumerate(items):
        value = item.get(key, "") if isinstance(item, dict) else ""
        if not isinstance(value, str):
            raise InputError("an OSM tag is a string", source=source,
                             field=f"{field}[{i}].{key}", value=value)
        column[i] = value
    return column


def _column(items: list[Any], key: str, source: str, field: str) -> np.ndarray:
    """The numeric ``key`` of every item, or an InputError at the first bad one."""
    try:
        raw = [item[key] for item in items]
    except (KeyError, TypeError):
        raw = [item.get(key) if isinstance(item, dict) else None for item in items]
    if set(map(type, raw)) <= {int, float}:
        values = np.array(raw, dtype=np.float64)
        if np.isfinite(values).all():
            return values
    for i, value in enumerate(raw):
        if type(value) not in (int, float) or not np.isfinite(value):
            raise InputError("a terrain file gives this number on every item",
                             source=source, field=f"{field}[{i}].{key}", value=value)
    raise AssertionError("unreachable: a bad value was found above")
