"""Terrains of the multi-criteria problem: a graph whose edges carry a distance, a maximum
slope and hidden traits (thesis §5.2.1).

The thesis' simulator links the graph to a 3D map; all that a planner or a learner can
read of an edge there is its distance and its maximum slope (§5.2.1: "we are unable to
retrieve more information for an edge than only its distance and maximum slope").  The
vehicle, however, meets more than that, so an edge here also carries three *hidden*
traits that only the simulator reads:

- ``surface``: ``paved``, ``gravel``, ``dirt`` or ``clay`` (how soon rain turns it into
  mud: :data:`~maneuver.problems.multicriteria.simulator.MUD_RAIN`);
- ``cover``: ``open``, ``sparse`` or ``forest`` (exposure to wind, how fog hides the
  landmarks);
- ``roughness``: a number in ``[0, 1]`` (ruts, stones: how badly mud and bumps hurt).

A terrain comes from the itinerary's terrain generator (:func:`generate_terrain`) or
from a user's node-link JSON file whose edges carry ``max_slope`` and optionally the
hidden traits (:func:`read_terrain`; docs/file-formats.md, "Terrain edge
attributes").  Whatever is not given is drawn per edge from the seed, so a terrain is
reproducible from its file (or generator parameters) and its seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary.formats.graph_formats import graph_from_node_link
from maneuver.problems.itinerary.formats.json_files import read_json_file
from maneuver.problems.itinerary.generators import make_rng, terrain_graph
from maneuver.problems.itinerary.model import Graph

SURFACES = ("paved", "gravel", "dirt", "clay")
COVERS = ("open", "sparse", "forest")
#: Shares of the surfaces and covers drawn for an edge that does not give its own.
SURFACE_SHARES = (0.15, 0.35, 0.35, 0.15)
COVER_SHARES = (0.40, 0.35, 0.25)
#: Slopes drawn for a generated edge: ``SLOPE_SCALE * Beta(1.6, 4)`` degrees (mean about
#: 10 degrees, one edge in twenty above 22), rounded to 0.01 degree.
SLOPE_SCALE = 35.0
SLOPE_BETA = (1.6, 4.0)
MAX_SLOPE = 90.0
#: Side of the square of a generated terrain, in metres: with the default 300 nodes the
#: Delaunay edges are about 100-900 m long (median about 330 m).
DEFAULT_SIDE = 6000.0
#: The sides a generated terrain may have, in metres (1 m to 10,000 km): outside them
#: the points' coordinates lose the precision the Delaunay triangulation needs
#: (Qhull fails on 1e-300 and on 1e308, whose squares overflow).
MIN_SIDE = 1.0
MAX_SIDE = 1e7


def side_problem(value: Any) -> str | None:
    """Why ``value`` cannot be a generated terrain's side, or ``None`` when it can."""
    reason = f"expected a number of metres from {MIN_SIDE:g} to {MAX_SIDE:g}"
    if isinstance(value, bool) or not isinstance(value, int | float):
        return reason
    if isinstance(value, int) and not -10**9 < value < 10**9:  # float() may overflow
        return reason
    return None if MIN_SIDE <= float(value) <= MAX_SIDE else reason


@dataclass(frozen=True, eq=False)
class Terrain:
    """A graph and, per canonical edge ``k`` (``graph.edge_tails[k]``-``edge_heads[k]``),
    its maximum slope (degrees), surface and cover (indices into :data:`SURFACES`,
    :data:`COVERS`) and roughness.  The distance of edge ``k`` is its weight.

    Undirected only: the thesis' terrains are (§5.1), and a slope is read the same way in
    both directions of an edge here.
    """

    graph: Graph
    max_slope: np.ndarray
    surface: np.ndarray
    cover: np.ndarray
    roughness: np.ndarray

    def __post_init__(self) -> None:
        if self.graph.directed:
            raise InputError("a terrain graph must be undirected", field="directed",
                             value=True)
        m = self.graph.m
        for name in ("max_slope", "surface", "cover", "roughness"):
            array = np.asarray(getattr(self, name))
            if array.shape != (m,):
                raise ValueError(f"{name} must hold one value per edge ({m}), "
                                 f"got shape {array.shape}")
            array = array.copy()
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    @property
    def distance(self) -> np.ndarray:
        """The distance of every edge (its weight, metres)."""
        return self.graph.edge_weights

    def edge_index(self, u: int, v: int) -> int:
        """The canonical edge index of node indices ``u``-``v`` (either order)."""
        lookup = self._lookup()
        key = (min(u, v), max(u, v))
        if key not in lookup:
            ids = self.graph.node_ids
            raise InputError(f"no edge between {ids[u]!r} and {ids[v]!r}", field="path",
                             value=[ids[u], ids[v]])
        return lookup[key]

    def _lookup(self) -> dict[tuple[int, int], int]:
        cached = self.__dict__.get("_edges")
        if cached is None:
            cached = {(int(t), int(h)): k for k, (t, h) in enumerate(
                zip(self.graph.edge_tails.tolist(), self.graph.edge_heads.tolist(),
                    strict=True))}
            object.__setattr__(self, "_edges", cached)
        return cached

    def fingerprint(self) -> str:
        """The graph's fingerprint (the traits are a function of it and the seed)."""
        return self.graph.fingerprint()


def draw_traits(m: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Slopes and hidden traits of ``m`` edges, in a fixed draw order (slope, surface,
    cover, roughness), so that the same seed gives the same traits."""
    slope = np.round(SLOPE_SCALE * rng.beta(*SLOPE_BETA, size=m), 2)
    surface = rng.choice(len(SURFACES), size=m, p=SURFACE_SHARES).astype(np.int8)
    cover = rng.choice(len(COVERS), size=m, p=COVER_SHARES).astype(np.int8)
    roughness = np.round(rng.random(m), 3)
    return {"max_slope": slope, "surface": surface, "cover": cover, "roughness": roughness}


def generate_terrain(n: int, seed: int, side: float = DEFAULT_SIDE) -> Terrain:
    """A terrain of ``n`` nodes: the itinerary's Delaunay terrain graph on a ``side`` x
    ``side`` metre square (seed ``seed``), traits drawn from ``[seed, 1]``.  The
    callers check ``side`` with :func:`side_problem` first."""
    graph = terrain_graph(n, seed=seed, scale=side)
    return Terrain(graph, **draw_traits(graph.m, trait_rng(seed)))


def trait_rng(seed: int) -> np.random.Generator:
    """The generator of the traits of a terrain of seed ``seed`` (apart from the one of
    its graph, so that a file and a generated terrain draw their traits alike)."""
    make_rng(seed)  # the same check of the seed as the graph generator's
    return np.random.default_rng([int(seed), 1])


def _number(value: Any, low: float, high: float) -> bool:
    return (not isinstance(value, bool) and isinstance(value, int | float)
            and low <= float(value) <= high)


def terrain_from_node_link(data: Any, seed: int, source: str | None = None) -> Terrain:
    """A terrain from node-link data whose edges carry ``max_slope`` (degrees, 0-90) and
    optionally ``surface``, ``cover``, ``roughness``; missing hidden traits are drawn
    from ``seed`` (per edge, in the canonical edge order)."""
    if isinstance(data, dict) and data.get("directed", False) is True:
        raise InputError("a terrain graph must be undirected (an elevation model "
                         "imported with cost energy is directed: import it with cost "
                         "length or time)", source=source, field="directed", value=True)
    graph = graph_from_node_link(data, source=source, directed=False)
    lengths = _lengths_wanted(data, graph.m)
    key = "links" if "links" in data else "edges"
    drawn = draw_traits(graph.m, trait_rng(seed))
    found: dict[str, np.ndarray] = {name: drawn[name].copy() for name in drawn}
    seen: set[int] = set()
    for i, item in enumerate(data[key]):
        field = f"{key}[{i}]"
        u, v = graph.index[item["source"]], graph.index[item["target"]]
        if u == v:
            raise InputError("a terrain edge cannot be a self loop", source=source,
                             field=field, value=item["source"])
        k = _edge_of(graph, u, v)
        if k in seen:
            raise InputError("a terrain holds one edge per pair of nodes (parallel edge)",
                             source=source, field=field,
                             value=[item["source"], item["target"]])
        seen.add(k)
        if "max_slope" not in item:
            raise InputError("missing field (the maximum slope of the edge, degrees)",
                             source=source, field=f"{field}.max_slope")
        slope = item["max_slope"]
        if not _number(slope, 0.0, MAX_SLOPE):
            raise InputError(f"expected a number of degrees from 0 to {MAX_SLOPE:g}",
                             source=source, field=f"{field}.max_slope", value=slope)
        found["max_slope"][k] = float(slope)
        if lengths is not None:
            lengths[k] = _length_of(item, field, source)
        for name, names in (("surface", SURFACES), ("cover", COVERS)):
            if name in item:
                if item[name] not in names:
                    raise InputError(f"expected one of {', '.join(names)}", source=source,
                                     field=f"{field}.{name}", value=item[name])
                found[name][k] = names.index(item[name])
        if "roughness" in item:
            if not _number(item["roughness"], 0.0, 1.0):
                raise InputError("expected a number from 0 to 1", source=source,
                                 field=f"{field}.roughness", value=item["roughness"])
            found["roughness"][k] = float(item["roughness"])
    if lengths is not None:
        graph = Graph(graph.node_ids, graph.edge_tails, graph.edge_heads, lengths,
                      positions=graph.positions, source=source)
    return Terrain(graph, **found)


def _lengths_wanted(data: dict[str, Any], m: int) -> np.ndarray | None:
    """Room for the edges' ``length`` when the file's weight is another cost: a graph
    ``maneuver import`` priced by time keeps the metres in ``length``, and the
    distance the planner reads (§5.2.1) is metres."""
    header = data.get("graph")
    attribute = header.get("weight_attribute") if isinstance(header, dict) else None
    if attribute in (None, "weight", "length"):
        return None
    return np.zeros(m, dtype=np.float64)


def _length_of(item: dict[str, Any], field: str, source: str | None) -> float:
    value = item.get("length")
    if not _number(value, 0.0, math.inf) or not math.isfinite(float(value)):
        raise InputError("expected the edge's length in metres (the file's weight is "
                         "not a distance)", source=source, field=f"{field}.length",
                         value=value)
    return float(value)


def _edge_of(graph: Graph, u: int, v: int) -> int:
    tail, head = min(u, v), max(u, v)
    start = int(np.searchsorted(graph.edge_tails, tail, side="left"))
    stop = int(np.searchsorted(graph.edge_tails, tail, side="right"))
    offset = int(np.searchsorted(graph.edge_heads[start:stop], head))
    return start + offset


def read_terrain(path: str | Path, seed: int) -> Terrain:
    """A terrain from a node-link JSON file (:func:`terrain_from_node_link`)."""
    source = str(path)
    file = Path(path)
    if file.suffix.lower() != ".json":
        raise InputError("a terrain file is node-link JSON (.json): other graph formats "
                         "carry no slopes", source=source, value=file.suffix or file.name)
    return terrain_from_node_link(read_json_file(file), seed, source=source)


def terrain_to_node_link(terrain: Terrain) -> dict[str, Any]:
    """Node-link data of ``terrain`` with every edge attribute (hidden traits included),
    readable by :func:`terrain_from_node_link`."""
    graph = terrain.graph
    ids = graph.node_ids
    if graph.positions is None:
        nodes = [{"id": v} for v in ids]
    else:
        nodes = [{"id": v, "pos": [float(x), float(y)]}
                 for v, (x, y) in zip(ids, graph.positions, strict=True)]
    edges = []
    for k, (t, h) in enumerate(zip(graph.edge_tails.tolist(), graph.edge_heads.tolist(),
                                   strict=True)):
        edges.append({"source": ids[t], "target": ids[h],
                      "weight": float(graph.edge_weights[k]),
                      "max_slope": float(terrain.max_slope[k]),
                      "surface": SURFACES[int(terrain.surface[k])],
                      "cover": COVERS[int(terrain.cover[k])],
                      "roughness": float(terrain.roughness[k])})
    return {"directed": False, "multigraph": False, "graph": {}, "nodes": nodes,
            "edges": edges}
