"""Seeded generators of graphs and missions (thesis §3.2.3.1, §4.3.2, §4.3.3).

Every generator takes ``seed`` (an ``int`` or a ``numpy.random.Generator``) and gives
the same output for the same seed, so a benchmark or a training set can be rebuilt
from its parameters alone.

- :func:`random_connected_graph`: the 1000-node, 10%-connectivity graphs of §4.3.3.
- :func:`terrain_graph`: planar terrain-like graphs with positions, standing in for
  the 15-25 node AUGV crisis graphs of §3.2.3 / §3.3.5 and larger terrains.
- :func:`algorithm1_instances`: the instance generator of Algorithm 1 (§3.2.3.1).
- :func:`uniform_instances`: uniform instances used for training in §4.3.2.
- :func:`with_route_constraints`: the same missions with random excluded nodes and
  edges and a crossing limit (§7.2, future work 1).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.sparse.csgraph import connected_components
from scipy.spatial import Delaunay, cKDTree

from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.problems.itinerary.paths.reduction import check_feasible
from maneuver.problems.itinerary.paths.shortest_paths import ShortestPaths, shortest_paths

Seed = int | np.random.Generator

DEFAULT_SCALE = 1000.0
"""Terrain coordinates: the unit square scaled to a 1000 x 1000 area."""


def make_rng(seed: Seed) -> np.random.Generator:
    """A generator from ``seed``; ``None`` is refused (results must be reproducible)."""
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise TypeError(f"seed must be an int or a numpy Generator, not {seed!r}")
    return np.random.default_rng(int(seed))


def _count(name: str, value: Any, minimum: int = 0) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _share(ratio: float, count: int) -> int:
    """``ceil(ratio * count)``, at least 1 when ``count > 0``: the kept part of a decimation."""
    if count == 0:
        return 0
    return min(count, max(1, math.ceil(ratio * count - 1e-9)))


# -- graphs -------------------------------------------------------------------------------

def _sample_positions(total: int, p: float, rng: np.random.Generator) -> np.ndarray:
    """Sorted positions in ``0..total-1``, each kept independently with probability ``p``.

    Geometric gaps between kept positions (Batagelj & Brandes, 2005) cost ``O(p * total)``
    memory and time instead of one random draw per pair.
    """
    if p <= 0 or total == 0:
        return np.empty(0, dtype=np.int64)
    if p >= 1:
        return np.arange(total, dtype=np.int64)
    chunks = []
    position = -1
    batch = int(p * total * 1.05) + 64
    while position < total:
        gaps = np.minimum(rng.geometric(p, size=batch), total + 1)  # no int64 overflow
        steps = np.cumsum(gaps) + position
        chunks.append(steps)
        position = int(steps[-1])
    kept = np.concatenate(chunks)
    return kept[kept < total]


def random_connected_graph(n: int, p: float, seed: Seed,
                           weight_range: tuple[int, int] = (1, 100),
                           directed: bool = False) -> Graph:
    """A connected G(n, p) graph with uniform integer weights (thesis §4.3.3).

    A random spanning tree (a random recursive tree over a random permutation) is laid
    first, then every other pair gets an edge with probability ``p``, so the graph is
    connected whatever ``p``.  Directed graphs get a random Hamiltonian cycle instead
    of the tree (strongly connected) and each ordered pair with probability ``p``.
    Weights are drawn uniformly in ``weight_range`` (inclusive), once per edge.
    Nodes are the integers ``0..n-1``.
    """
    n = _count("n", n, 1)
    if not 0 <= p <= 1:
        raise ValueError(f"p must be in [0, 1], got {p!r}")
    low, high = weight_range
    if (isinstance(low, bool) or isinstance(high, bool)
            or not isinstance(low, int | np.integer) or not isinstance(high, int | np.integer)
            or not 0 <= low <= high):
        raise ValueError(f"weight_range must be integers 0 <= low <= high, got {weight_range!r}")
    rng = make_rng(seed)
    perm = rng.permutation(n).astype(np.int64)
    if directed:
        total = n * (n - 1)
        tails, heads = perm, np.roll(perm, -1)
        if n > 1:
            base = tails * (n - 1) + np.where(heads < tails, heads, heads - 1)
        else:
            base = np.empty(0, dtype=np.int64)
        linear = np.union1d(base, _sample_positions(total, p, rng))
        tails = linear // max(n - 1, 1)
        rest = linear % max(n - 1, 1)
        heads = np.where(rest < tails, rest, rest + 1)
    else:
        total = n * (n - 1) // 2
        parents = perm[(rng.random(n - 1) * np.arange(1, n)).astype(np.int64)]
        a, b = np.minimum(perm[1:], parents), np.maximum(perm[1:], parents)
        rows = np.arange(n, dtype=np.int64)
        starts = rows * (2 * n - rows - 1) // 2  # linear index of pair (i, i + 1)
        base = starts[a] + (b - a - 1)
        linear = np.union1d(base, _sample_positions(total, p, rng))
        tails = np.searchsorted(starts, linear, side="right") - 1
        heads = linear - starts[tails] + tails + 1
    weights = rng.integers(int(low), int(high), size=linear.size, endpoint=True)
    return Graph.from_arrays(list(range(n)), tails, heads, weights.astype(np.float64),
                             directed=directed)


def _euclidean(points: np.ndarray, tails: np.ndarray, heads: np.ndarray) -> np.ndarray:
    return np.round(np.linalg.norm(points[tails] - points[heads], axis=1), 1)


def terrain_graph(n: int, seed: Seed, method: str = "delaunay", radius: float | None = None,
                  scale: float = DEFAULT_SCALE) -> Graph:
    """A connected planar-ish terrain graph with positions (thesis §3.2.3, §3.3.5).

    Points are uniform in the unit square scaled by ``scale``; weights are Euclidean
    lengths rounded to one decimal.  ``method="delaunay"`` links the Delaunay
    triangulation (planar, always connected); ``method="geometric"`` links pairs closer
    than ``radius`` (a fraction of the side; default ``sqrt(2 ln n / (pi n))``, a bit
    above the connectivity threshold), then joins components by their nearest pairs.
    """
    n = _count("n", n, 1)
    rng = make_rng(seed)
    points = rng.random((n, 2)) * scale
    if method == "delaunay":
        if n <= 3:
            tails, heads = np.triu_indices(n, 1)
        else:
            simplices = Delaunay(points).simplices.astype(np.int64)
            tails = simplices[:, [0, 1, 2]].ravel()
            heads = simplices[:, [1, 2, 0]].ravel()
    elif method == "geometric":
        if radius is None:
            radius = math.sqrt(2 * math.log(max(n, 2)) / (math.pi * max(n, 2)))
        if not radius > 0:
            raise ValueError(f"radius must be > 0, got {radius!r}")
        pairs = cKDTree(points).query_pairs(radius * scale, output_type="ndarray")
        tails, heads = _join_components(points, pairs[:, 0].astype(np.int64),
                                        pairs[:, 1].astype(np.int64))
    else:
        raise ValueError(f"unknown method {method!r}; known: delaunay, geometric")
    tails = np.asarray(tails, dtype=np.int64)
    heads = np.asarray(heads, dtype=np.int64)
    return Graph.from_arrays(list(range(n)), tails, heads, _euclidean(points, tails, heads),
                             positions=points)


def _join_components(points: np.ndarray, tails: np.ndarray,
                     heads: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Add, while several components remain, the shortest link out of the smallest one."""
    n = points.shape[0]
    tails, heads = list(tails), list(heads)
    while True:
        graph = Graph.from_arrays(list(range(n)), tails, heads, np.ones(len(tails)))
        count, labels = connected_components(graph.adjacency_matrix(weighted=False),
                                             directed=False)
        if count <= 1:
            return np.array(tails, dtype=np.int64), np.array(heads, dtype=np.int64)
        smallest = np.argmin(np.bincount(labels))
        inside = np.flatnonzero(labels == smallest)
        outside = np.flatnonzero(labels != smallest)
        distance, nearest = cKDTree(points[outside]).query(points[inside])
        best = int(np.argmin(distance))
        tails.append(int(inside[best]))
        heads.append(int(outside[nearest[best]]))


# -- instances ----------------------------------------------------------------------------

def _paths_for(graph: Graph, sp: ShortestPaths | None) -> ShortestPaths:
    if sp is None:
        return shortest_paths(graph)
    if sp.fingerprint != graph.fingerprint():
        raise ValueError("sp was computed for another graph")
    return sp


def longest_pairs(dist: np.ndarray, pair_ratio: float = 0.10) -> np.ndarray:
    """Ordered pairs ``(v, v')``, ``v != v'``, with the longest finite shortest paths.

    The decimation of Algorithm 1, step [3] (thesis §3.2.3.1): keep
    ``ceil(pair_ratio * count)`` of the ``count`` reachable ordered pairs, longest
    first; ties are broken by row-major position so the result is deterministic.
    Returns a ``(p, 2)`` int64 array of node indices.
    """
    n = dist.shape[0]
    flat = dist.ravel()
    usable = np.isfinite(flat)
    usable[:: n + 1] = False
    candidates = np.flatnonzero(usable)
    keep = _share(pair_ratio, candidates.size)
    chosen = candidates[np.argsort(-flat[candidates], kind="stable")[:keep]]
    return np.stack([chosen // n, chosen % n], axis=1).astype(np.int64)


def algorithm1_instances(graph: Graph, gamma: int, delta: int, seed: Seed,
                         pair_ratio: float = 0.10, mandatory_ratio: float = 0.50,
                         sp: ShortestPaths | None = None,
                         max_pairs: int | None = None,
                         max_instances: int | None = None) -> list[Mission]:
    """Instances by the thesis' Algorithm 1 (§3.2.3.1), likely to have long solutions.

    1. Keep the ``pair_ratio`` share of ordered pairs ``(v, v')`` with the longest
       shortest-path costs (:func:`longest_pairs`); pairs that cannot be joined
       (directed graphs) are left out.
    2. For each kept pair, longest first, make ``gamma`` instances of ``delta``
       mandatory nodes chosen recursively (``SelectMandatory``): among the remaining
       candidates (``V - {v, v'}`` minus those chosen), keep the ``mandatory_ratio``
       share (at least one) farthest from the previously selected node (``v`` at
       first), ties broken by node index, and pick one of them uniformly.

    ``mandatory`` lists the nodes in selection order.  On a graph that is not
    (strongly) connected, candidates are restricted to nodes reachable from the
    previous one and reaching ``v'`` so every instance is feasible; an instance whose
    candidates run out before ``delta`` picks is skipped.  ``max_pairs`` draws that
    many pairs uniformly from the kept ones (keeping their order), e.g. to make 100
    instances on a 1000-node graph (§4.3.3) without ~10^5 pairs.  ``max_instances``
    stops after that many: the first ``max_instances`` of the full list, drawn
    without the rest (the draws are made pair after pair, longest first).
    """
    n = graph.n
    gamma = _count("gamma", gamma)
    delta = _count("delta", delta)
    if delta > n - 2:
        raise ValueError(f"delta={delta} mandatory nodes cannot be chosen on a graph of "
                         f"{n} nodes: at most n - 2 = {max(n - 2, 0)}")
    for name, ratio in (("pair_ratio", pair_ratio), ("mandatory_ratio", mandatory_ratio)):
        if not 0 < ratio <= 1:
            raise ValueError(f"{name} must be in (0, 1], got {ratio!r}")
    rng = make_rng(seed)
    dist = _paths_for(graph, sp).dist
    pairs = longest_pairs(dist, pair_ratio)
    if max_pairs is not None and _count("max_pairs", max_pairs) < len(pairs):
        pairs = pairs[np.sort(rng.choice(len(pairs), size=max_pairs, replace=False))]
    finite = np.isfinite(dist)
    all_finite = bool(finite.all())
    ids = graph.node_ids
    missions = []
    limit = None if max_instances is None else _count("max_instances", max_instances)
    for v, w in pairs.tolist():
        if limit is not None and len(missions) >= limit:
            break
        for _ in range(gamma):
            if limit is not None and len(missions) >= limit:
                break
            chosen = _select_mandatory(dist, finite, all_finite, v, w, delta,
                                       mandatory_ratio, rng)
            if chosen is not None:
                missions.append(Mission(graph, ids[v], ids[w], tuple(ids[c] for c in chosen)))
    return missions


def _select_mandatory(dist: np.ndarray, finite: np.ndarray, all_finite: bool, start: int,
                      dest: int, delta: int, ratio: float,
                      rng: np.random.Generator) -> list[int] | None:
    """Lines 11-20 of Algorithm 1: ``delta`` recursive ``SelectMandatory`` draws."""
    available = np.ones(dist.shape[0], dtype=bool)
    available[[start, dest]] = False
    if not all_finite:
        available &= finite[:, dest]
    chosen: list[int] = []
    previous = start
    for _ in range(delta):
        mask = available if all_finite else available & finite[previous]
        candidates = np.flatnonzero(mask)
        if candidates.size == 0:
            return None
        keep = _share(ratio, candidates.size)
        farthest = candidates[np.argsort(-dist[previous, candidates], kind="stable")[:keep]]
        previous = int(farthest[rng.integers(keep)])
        available[previous] = False
        chosen.append(previous)
    return chosen


def _strongly_connected(graph: Graph) -> bool:
    count, _ = connected_components(graph.adjacency_matrix(weighted=False),
                                    directed=graph.directed, connection="strong")
    return count <= 1


def uniform_instances(graph: Graph, count: int, n_mandatory: int | tuple[int, int],
                      seed: Seed, sp: ShortestPaths | None = None,
                      max_attempts: int = 1000) -> list[Mission]:
    """Instances with start, dest and mandatory nodes drawn uniformly (thesis §4.3.2).

    ``start != dest`` (the instance space of §3.1 counts ``n (n - 1)`` pairs) and the
    mandatory nodes are a uniform subset of the other nodes.  ``n_mandatory`` is the
    number of mandatory nodes, or an inclusive range ``(low, high)`` drawn uniformly
    per instance ("the number of nodes in M is also determined randomly").  On a
    graph that is not (strongly) connected, infeasible draws are redrawn, at most
    ``max_attempts`` times per instance.
    """
    n = graph.n
    count = _count("count", count)
    if n < 2:
        raise ValueError("uniform instances need at least 2 nodes")
    if isinstance(n_mandatory, tuple):
        low, high = (_count("n_mandatory", value) for value in n_mandatory)
    else:
        low = high = _count("n_mandatory", n_mandatory)
    if low > high or high > n - 2:
        raise ValueError(f"n_mandatory={n_mandatory!r} must lie in 0..n-2 = 0..{n - 2} "
                         "(low <= high)")
    rng = make_rng(seed)
    paths = None if _strongly_connected(graph) else _paths_for(graph, sp)
    ids = graph.node_ids
    nodes = np.arange(n)
    missions = []
    for _ in range(count):
        for _attempt in range(max_attempts):
            start = int(rng.integers(n))
            dest = int(rng.integers(n - 1))
            dest += dest >= start
            size = int(rng.integers(low, high, endpoint=True))
            others = nodes[(nodes != start) & (nodes != dest)]
            picked = rng.choice(others, size=size, replace=False)
            mission = Mission(graph, ids[start], ids[dest], tuple(ids[int(i)] for i in picked))
            if paths is None or check_feasible(mission, paths) is None:
                missions.append(mission)
                break
        else:
            raise ValueError(f"no feasible instance found in {max_attempts} draws; the graph "
                             "is too weakly connected for uniform instances")
    return missions


def with_route_constraints(missions: list[Mission], seed: Seed, *, excluded_nodes: int = 0,
                           excluded_edges: int = 0, max_crossings: int | None = None,
                           max_attempts: int = 100) -> list[Mission]:
    """The same missions with random route constraints (thesis §7.2, future work 1).

    Per mission, ``excluded_nodes`` nodes other than its terminals and
    ``excluded_edges`` edges are drawn uniformly, redrawn (at most ``max_attempts``
    times) until the terminals stay connected on the routing graph (a feasible
    exclusion: a walk exists); ``max_crossings`` bounds every edge (a mission may then
    be infeasible, e.g. a mandatory leaf under a limit of 1: the flow model proves it,
    which is a test of its own).  Seeded like every generator here.
    """
    from maneuver.problems.itinerary.constraints import RouteConstraints
    from maneuver.problems.itinerary.paths.reduction import terminal_nodes
    from maneuver.problems.itinerary.paths.terminal_paths import TerminalPaths

    excluded_nodes = _count("excluded_nodes", excluded_nodes)
    excluded_edges = _count("excluded_edges", excluded_edges)
    if max_crossings is not None and _count("max_crossings", max_crossings) < 1:
        raise ValueError("max_crossings must be at least 1 (exclude edges instead)")
    rng = make_rng(seed)
    constrained = []
    for mission in missions:
        graph = mission.graph
        ids = graph.node_ids
        terminals = {mission.start_index, mission.dest_index,
                     *mission.mandatory_indices.tolist()}
        free = np.array([i for i in range(graph.n) if i not in terminals], dtype=np.int64)
        if excluded_nodes > free.size or excluded_edges > graph.m:
            raise ValueError(f"cannot exclude {excluded_nodes} nodes and {excluded_edges} "
                             f"edges of a graph of {graph.n} nodes and {graph.m} edges whose "
                             f"mission has {len(terminals)} terminals")
        for _attempt in range(max_attempts):
            nodes = rng.choice(free, size=excluded_nodes, replace=False)
            edges = rng.choice(graph.m, size=excluded_edges, replace=False)
            constraints = RouteConstraints(
                tuple(ids[int(v)] for v in nodes),
                tuple((ids[int(graph.edge_tails[e])], ids[int(graph.edge_heads[e])])
                      for e in edges),
                max_crossings)
            candidate = Mission(graph, mission.start, mission.dest, mission.mandatory,
                                mission.name, constraints)
            paths = TerminalPaths(candidate.routing_graph)
            paths.compute(terminal_nodes(candidate).tolist(), None)
            if check_feasible(candidate, paths) is None:
                constrained.append(candidate)
                break
        else:
            raise ValueError(f"no exclusion of {excluded_nodes} nodes and {excluded_edges} "
                             f"edges keeps the mission feasible in {max_attempts} draws")
    return constrained
