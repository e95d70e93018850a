"""Terrains from real maps: an elevation model (GeoTIFF), a terrain JSON written by
``maneuver import``, or a road map whose edges carry a DEM's slopes (thesis §5.2.1).

The thesis' planner reads two things of an edge, its distance and its maximum slope
(§5.2.1: "we are unable to retrieve more information for an edge than only its
distance and maximum slope").  On a real map both are measured: the elevation package
(:mod:`maneuver.problems.itinerary.terrain`) samples each edge's elevation profile and
keeps its steepest segment as ``edge_data["max_slope"]`` and its 3-D length as
``edge_data["length"]``.  The simulator's hidden traits are taken from the map where
it says them (OpenStreetMap tags) and drawn from the seed where it does not, exactly
as a node-link terrain file's missing traits are:

- ``surface`` from the OSM ``surface`` tag (:data:`SURFACE_OF_OSM`), else from
  ``tracktype`` (:data:`SURFACE_OF_TRACKTYPE`);
- ``roughness`` from ``smoothness`` (:data:`ROUGHNESS_OF_SMOOTHNESS`);
- ``cover`` (open, sparse, forest) is never on these maps: always drawn.

A tag value outside the tables (``cobblestone:flattened``, a typo) counts as absent:
the edge keeps its drawn trait.  docs/problems/multicriteria.md, "Terrains from
maps", gives the tables and which map attribute feeds which term of the vehicle rule.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary.maps.mapgraph import MapGraph
from maneuver.problems.itinerary.model import Graph
from maneuver.problems.itinerary.terrain.elevation import is_dem_file
from maneuver.problems.multicriteria.terrain import (
    MAX_SLOPE,
    SURFACES,
    Terrain,
    draw_traits,
    read_terrain,
    trait_rng,
)

__all__ = ["ROUGHNESS_OF_SMOOTHNESS", "SURFACE_OF_OSM", "SURFACE_OF_TRACKTYPE",
           "load_terrain", "read_map_terrain", "terrain_from_map", "terrain_name"]

#: OSM ``surface`` values onto the simulator's surfaces (how soon rain makes mud:
#: paved never, gravel past rain 6, dirt past 4, clay past 2).
SURFACE_OF_OSM: dict[str, str] = {
    **dict.fromkeys(("asphalt", "paved", "concrete", "concrete:plates", "concrete:lanes",
                     "paving_stones", "sett", "cobblestone", "chipseal", "metal", "wood"),
                    "paved"),
    **dict.fromkeys(("compacted", "fine_gravel", "gravel", "pebblestone", "rock",
                     "unpaved"), "gravel"),
    **dict.fromkeys(("dirt", "ground", "earth", "grass", "sand", "grass_paver"), "dirt"),
    **dict.fromkeys(("mud", "clay"), "clay"),
}
#: OSM ``tracktype`` (the firmness grade of a track), read where ``surface`` says nothing.
SURFACE_OF_TRACKTYPE: dict[str, str] = {
    "grade1": "paved", "grade2": "gravel", "grade3": "dirt", "grade4": "clay",
    "grade5": "clay",
}
#: OSM ``smoothness`` onto the simulator's roughness (0 smooth .. 1 impassable ruts).
ROUGHNESS_OF_SMOOTHNESS: dict[str, float] = {
    "excellent": 0.0, "good": 0.15, "intermediate": 0.35, "bad": 0.55,
    "very_bad": 0.7, "horrible": 0.85, "very_horrible": 0.95, "impassable": 1.0,
}


def _tags(edge_data: dict[str, np.ndarray], name: str, m: int) -> list[str] | None:
    """The string column ``name`` of ``edge_data``, lower-cased, or ``None``."""
    if name not in edge_data:
        return None
    column = np.asarray(edge_data[name])
    if column.shape != (m,):
        raise ValueError(f"edge_data[{name!r}] must hold one value per edge ({m}), "
                         f"got shape {column.shape}")
    return [str(value).strip().lower() if value is not None else "" for value in column]


def _surface_from_tags(edge_data: dict[str, np.ndarray], m: int) -> np.ndarray:
    """Per edge the index into :data:`SURFACES` the tags give, -1 where they give none."""
    out = np.full(m, -1, dtype=np.int64)
    for name, table in (("tracktype", SURFACE_OF_TRACKTYPE), ("surface", SURFACE_OF_OSM)):
        tags = _tags(edge_data, name, m)  # surface last: it overrides the track grade
        if tags is None:
            continue
        for k, tag in enumerate(tags):
            if tag in table:
                out[k] = SURFACES.index(table[tag])
    return out


def _checked_slopes(slopes: Any, graph: Graph, source: str | None) -> np.ndarray:
    values = np.asarray(slopes, dtype=np.float64)
    if values.shape != (graph.m,):
        raise ValueError(f"edge_data['max_slope'] must hold one value per edge "
                         f"({graph.m}), got shape {values.shape}")
    bad = ~(np.isfinite(values) & (values >= 0.0) & (values <= MAX_SLOPE))
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        ids = graph.node_ids
        edge = f"{ids[graph.edge_tails[k]]!r}-{ids[graph.edge_heads[k]]!r}"
        raise InputError(f"edge {edge}: expected a maximum slope of 0 to {MAX_SLOPE:g} "
                         "degrees (an edge of the map without an elevation profile?)",
                         source=source, field="max_slope", value=float(values[k]))
    return values


def terrain_from_map(graph_map: MapGraph, seed: int, source: str | None = None) -> Terrain:
    """A terrain of ``graph_map``: its edges' measured ``max_slope``, its ``length`` as
    the distance (the weight when the map has no ``length``), the hidden traits from
    its OSM tags where present and from ``seed`` elsewhere (module docstring).

    Refused in one line: a directed map (an elevation model priced by energy: the
    climb differs by direction, the simulator's slope does not), a map without slopes.
    """
    graph, data = graph_map.graph, graph_map.edge_data
    if graph.directed:
        raise InputError(f"a terrain graph must be undirected; this map is directed "
                         f"(cost {graph_map.weight!r}): read an elevation model with "
                         "cost length or time", source=source, field="directed",
                         value=True)
    if "max_slope" not in data:
        raise InputError("this map's edges carry no max_slope: read an elevation model "
                         "(.tif) or a terrain JSON written by 'maneuver import'",
                         source=source, field="max_slope")
    slopes = _checked_slopes(data["max_slope"], graph, source)
    if "length" in data and graph_map.weight != "length":
        graph = Graph(graph.node_ids, graph.edge_tails, graph.edge_heads,
                      np.asarray(data["length"], dtype=np.float64), directed=False,
                      positions=graph.positions, source=source)
    traits = draw_traits(graph.m, trait_rng(seed))
    traits["max_slope"] = slopes
    surface = _surface_from_tags(data, graph.m)
    traits["surface"] = np.where(surface >= 0, surface, traits["surface"]).astype(np.int8)
    smoothness = _tags(data, "smoothness", graph.m)
    if smoothness is not None:
        traits["roughness"] = np.array(
            [ROUGHNESS_OF_SMOOTHNESS.get(tag, float(drawn))
             for tag, drawn in zip(smoothness, traits["roughness"], strict=True)])
    return Terrain(graph, **traits)


def add_sampling_arguments(parser: Any) -> None:
    """``--nodes`` and ``--step`` of the commands that take ``--terrain MAP``
    (``maneuver generate multicriteria``, ``maneuver bench multicriteria``)."""
    parser.add_argument("--nodes", type=int, default=None,
                        help="generated terrain: nodes (default 60); with --terrain "
                             "DEM.tif: a sampled graph of that many points")
    parser.add_argument("--step", type=int, default=None,
                        help="with --terrain DEM.tif: a lattice over every K-th cell")


def check_sampling(terrain: Path | None, step: int | None, nodes: int | None) -> None:
    """``--step`` needs an elevation model, and an elevation model needs ``--step`` or
    ``--nodes`` (its whole lattice is far past what Algorithm 1's all-pairs paths
    take); one line naming the flag."""
    if terrain is None and step is not None:
        raise InputError("--step samples an elevation model: give --terrain DEM.tif",
                         field="--step", value=step)
    if terrain is not None and is_dem_file(terrain) and step is None and nodes is None:
        raise InputError("an elevation model needs --step K or --nodes N",
                         field="--terrain", value=str(terrain))


def read_map_terrain(path: str | Path, seed: int, *, step: int | None = None,
                     nodes: int | None = None) -> Terrain:
    """A terrain of a map file: an elevation model (``step``: every ``step``-th cell;
    ``nodes``: a sampled graph of that many points, drawn from ``seed``) read with
    cost length, or any other map whose edges carry ``max_slope``."""
    from maneuver.problems.itinerary.maps.loading import read_map

    file = Path(path)
    if step is not None and nodes is not None:
        raise InputError("give --step or --nodes, not both", source=str(file),
                         field="--nodes", value=nodes)
    if is_dem_file(file):
        options: dict[str, Any] = {"seed": seed}
        if nodes is not None:
            options["nodes"] = nodes
        elif step is not None:
            options["step"] = step
        graph_map = read_map(file, weight="length", **options)
    elif step is not None or nodes is not None:
        raise InputError("--step and --nodes sample an elevation model (.tif), not this "
                         "map", source=str(file), field="--step" if step else "--nodes")
    else:
        graph_map = read_map(file)
    return terrain_from_map(graph_map, seed, source=str(file))


def load_terrain(path: str | Path, seed: int, *, step: int | None = None,
                 nodes: int | None = None) -> Terrain:
    """A terrain of any file the commands take: node-link JSON through
    :func:`~.terrain.read_terrain` (a terrain written by ``maneuver import`` included),
    a map through :func:`read_map_terrain`."""
    file = Path(path)
    if file.suffix.lower() == ".json" and step is None and nodes is None:
        return read_terrain(file, seed)
    if file.suffix.lower() == ".json":
        raise InputError("--step and --nodes sample an elevation model (.tif), not a "
                         "terrain JSON", source=str(file),
                         field="--step" if step else "--nodes")
    return read_map_terrain(file, seed, step=step, nodes=nodes)


def terrain_name(path: str | Path, seed: int, *, step: int | None = None,
                 nodes: int | None = None) -> str:
    """The name a bench row gives a map terrain: the file's stem and its sampling."""
    stem = Path(path).stem
    if nodes is not None:
        return f"{stem}-nodes{nodes}-seed{seed}"
    if step is not None:
        return f"{stem}-step{step}"
    return stem
