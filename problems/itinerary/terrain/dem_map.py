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

from pathlib import Path
from typing import Any

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary.maps.mapgraph import MapGraph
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
    the one pass is most of an import's time saved)."""
    graph = road.graph
    ids = graph.node_ids
    node_columns = [road.node_data[key].tolist() for key in NODE_FACTS
                    if key in road.node_data]
    node_keys = [key for key in NODE_FACTS if key in road.node_data]
    positions = graph.positions.tolist() if graph.positions is not None else None
    nodes = []
    for i, node in enumerate(ids):
        item: dict[str, Any] = {"id": node}
        if positions is not None:
            item["pos"] = positions[i]
        for key, column in zip(node_keys, node_columns, strict=True):
            item[key] = column[i]
        nodes.append(item)
    edge_keys = [key for key in EDGE_FACTS if key in road.edge_data]
    columns = [road.edge_data[key].tolist() for key in edge_keys]
    names = ("source", "target", "weight", *edge_keys)
    tails = [ids[t] for t in graph.edge_tails.tolist()]
    heads = [ids[h] for h in graph.edge_heads.tolist()]
    edges = [dict(zip(names, row, strict=True))
             for row in zip(tails, heads, graph.edge_weights.tolist(), *columns, strict=True)]
    return {**data, "nodes": nodes, "edges": edges}


def terrain_data_from_node_link(data: dict[str, Any], graph: Graph,
                                source: str) -> tuple[dict[str, np.ndarray],
                                                      dict[str, np.ndarray]]:
    """The terrain facts of a node-link file ``maneuver import`` wrote from an
    elevation model, in ``graph``'s node and canonical edge order."""
    node_data: dict[str, np.ndarray] = {}
    edge_data: dict[str, np.ndarray] = {}
    nodes = data.get("nodes", [])
    key_name = "links" if "links" in data else "edges"
    edges = data.get(key_name, [])
    for key in NODE_FACTS:
        node_data[key] = _column(nodes, key, source, "nodes")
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
    for key in EDGE_FACTS:
        edge_data[key] = _column(edges, key, source, key_name)[order]
    gain, loss = edge_data["gain"], edge_data["loss"]
    flipped = swap[order]
    edge_data["gain"] = np.where(flipped, loss, gain)
    edge_data["loss"] = np.where(flipped, gain, loss)
    return node_data, edge_data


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
