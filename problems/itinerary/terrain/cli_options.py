"""The options of an elevation model on the command line (``maneuver import``,
``maneuver solve``, ``maneuver plot``) and what an imported file records of them."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from maneuver.errors import InputError
from maneuver.problems.itinerary.maps.mapgraph import MapGraph
from maneuver.problems.itinerary.terrain.costs import COST_MODELS, Vehicle
from maneuver.problems.itinerary.terrain.dem_map import META_TERRAIN, terrain_node_link
from maneuver.problems.itinerary.terrain.elevation import is_dem_file

__all__ = ["META_TERRAIN", "add_terrain_arguments", "terrain_facts", "terrain_node_link",
           "terrain_options"]

#: The stats of a terrain map an imported file keeps under ``graph.terrain``.
RECORDED = ("crs", "raster", "cell_size_m", "kind", "step", "nodes", "seed", "cells",
            "nodata_cells", "cost", "max_slope", "edges_too_steep", "edges_over_holes",
            "network", "dem", "dem_crs", "dem_cell_size_m", "edges_without_profile",
            "nodes_without_elevation", "edge_tags", "road_components")
#: The options of an elevation model; ``None`` means not given (one given to a map that
#: is no elevation model is refused rather than ignored).
TERRAIN_OPTIONS = ("step", "nodes", "seed", "max_slope", "bbox", "speed", "mass")


def add_terrain_arguments(group: Any) -> None:
    """``--step``, ``--nodes``, ``--seed``, ``--max-slope``, ``--cost``, ``--bbox``,
    ``--speed``, ``--mass``."""
    group.add_argument("--step", type=int, default=None, metavar="K",
                       help="lattice over every K-th row and column (default 1: every "
                            "cell, 8-neighbour edges)")
    group.add_argument("--nodes", type=int, default=None, metavar="N",
                       help="a sampled graph instead: N points over the land, Delaunay "
                            "edges")
    group.add_argument("--seed", type=int, default=None, help="seed of --nodes (default 0)")
    group.add_argument("--max-slope", type=float, default=None, metavar="DEG",
                       help="leave out edges steeper than DEG degrees")
    group.add_argument("--cost", choices=COST_MODELS, default=None,
                       help="edge cost: 3-D length (m, default), time (s) or energy (kJ, "
                            "a directed graph); same as --weight")
    group.add_argument("--bbox", type=float, nargs=4, default=None,
                       metavar=("WEST", "SOUTH", "EAST", "NORTH"),
                       help="read only this window of the raster (degrees)")
    group.add_argument("--speed", type=float, default=None, metavar="KMH",
                       help="the vehicle's flat-ground speed for --cost time (default 36)")
    group.add_argument("--mass", type=float, default=None, metavar="KG",
                       help="the vehicle's mass for --cost energy (default 1500)")


def terrain_options(args: argparse.Namespace, src: Path) -> dict[str, Any]:
    """The keyword options of ``read_map`` the command line gives for ``src``
    (``weight`` set from ``--cost``)."""
    given = {key: getattr(args, key, None) for key in TERRAIN_OPTIONS}
    given = {key: value for key, value in given.items() if value is not None}
    cost = getattr(args, "cost", None)
    if cost is not None:
        if getattr(args, "weight", None) not in (None, cost):
            raise InputError("--cost and --weight name two costs", field="cost",
                             value=cost)
        args.weight = cost
    if not is_dem_file(src):
        if given or cost is not None:
            name = sorted(given)[0] if given else "cost"
            raise InputError(f"--{name.replace('_', '-')} applies to an elevation model "
                             "(.tif)", source=str(src), field=name.replace("_", "-"))
        return {}
    vehicle = {}
    for flag, key, scale in (("speed", "speed", 1 / 3.6), ("mass", "mass", 1.0)):
        if key in given:
            value = given.pop(key)
            try:
                Vehicle(**{key: value * scale})
            except InputError:  # said in the command line's own unit
                raise InputError("expected a positive number (km/h for --speed, kg for "
                                 "--mass)", source=str(src), field=f"--{flag}",
                                 value=value) from None
            vehicle[key] = value * scale
    if vehicle:
        given["vehicle"] = Vehicle(**vehicle)
    if "bbox" in given:
        given["bbox"] = list(given["bbox"])
    given["show_progress"] = True
    return given


def terrain_facts(road: MapGraph) -> dict[str, Any]:
    """What an imported terrain file records of how it was built (a terrain file read
    back keeps what it recorded)."""
    if isinstance(road.stats.get(META_TERRAIN), dict):
        return dict(road.stats[META_TERRAIN])
    return {key: road.stats[key] for key in RECORDED if key in road.stats}
