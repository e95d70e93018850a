"""Route constraints of a mission: excluded nodes, excluded edges, crossing limits.

Thesis §7.2, future work 1: an operator forbids a zone (a node: a ford, a village),
a track (an edge: a bridge that will not hold) or limits how often an edge may be
driven (a track that degrades with each pass).  Two kinds of constraint behave very
differently for the solvers:

- **Exclusions** shrink the graph: the walk may only use the *routing graph*, the
  given graph without the excluded edges and without every edge at an excluded node.
  Shortest paths on it are shortest paths that respect the exclusions, so every
  solver that reasons on the terminal cost matrix (DP, branch and bound, A*, the
  closure MILP, the local search) stays exact on them, and so does the flow model.
- **Crossing limits** (``max_crossings`` for every edge, ``edge_max_crossings`` per
  edge; on an undirected graph both directions count) bound the number of times an
  edge appears in the walk.  A walk made of shortest paths may break them, so the
  closure-based solvers cannot express them: only solvers that price every arc (the
  flow model, ``x_a + x_reverse <= limit``) support them.  A stack whose solver does
  not is refused before any work (:mod:`maneuver.stack`, ``SolverSpec.supports``).

The routing graph keeps every node (indices stay those of the given graph, so
positions, models and the mission's indices still apply) and its edges are a
subsequence of the given graph's canonical edges, so :attr:`RoutingView.edges`
maps each routing edge back to the given edge (the multi-criteria problem reads its
per-edge attributes that way).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary.route_features import (  # noqa: F401  (public here too)
    EXCLUDED_EDGES,
    EXCLUDED_NODES,
    EXCLUSIONS,
    MAX_CROSSINGS,
    ROUTE_FEATURES,
)


@dataclass(frozen=True)
class RouteConstraints:
    """The constraints of a mission beyond its terminals (module docstring).

    Node ids are the graph's; edges are ``(u, v)`` pairs (either orientation on an
    undirected graph, the arc itself on a directed one).  ``max_crossings`` bounds
    every edge, ``edge_max_crossings`` (``(u, v, limit)`` triples) bounds single edges
    and overrides it there.  Limits are integers >= 1 (an edge that may not be used
    at all is an excluded edge).  Validated against the graph by
    :meth:`maneuver.problems.itinerary.model.Mission.create`.
    """

    excluded_nodes: tuple[Any, ...] = ()
    excluded_edges: tuple[tuple[Any, Any], ...] = ()
    max_crossings: int | None = None
    edge_max_crossings: tuple[tuple[Any, Any, int], ...] = ()

    def __bool__(self) -> bool:
        return bool(self.features())

    def features(self) -> tuple[str, ...]:
        """The features of :data:`ROUTE_FEATURES` these constraints use."""
        used = []
        if self.excluded_nodes:
            used.append(EXCLUDED_NODES)
        if self.excluded_edges:
            used.append(EXCLUDED_EDGES)
        if self.max_crossings is not None or self.edge_max_crossings:
            used.append(MAX_CROSSINGS)
        return tuple(used)

    @property
    def has_crossing_limits(self) -> bool:
        """Whether any edge has a crossing limit."""
        return MAX_CROSSINGS in self.features()


NO_CONSTRAINTS = RouteConstraints()


def with_no_through(constraints: RouteConstraints, no_through: Iterable[Any],
                    terminals: Iterable[Any]) -> tuple[RouteConstraints, int]:
    """``constraints`` with the no-through nodes of a map (TNTP zone centroids: a path
    may start or end there, never pass through) excluded, but for the mission's own
    terminals; and how many were added."""
    terminals = set(terminals)
    through = tuple(v for v in no_through
                    if v not in terminals and v not in constraints.excluded_nodes)
    if not through:
        return constraints, 0
    return RouteConstraints((*constraints.excluded_nodes, *through),
                            constraints.excluded_edges, constraints.max_crossings,
                            constraints.edge_max_crossings), len(through)


def mission_features(mission: Any) -> tuple[str, ...]:
    """The itinerary problem's ``instance_features``: what a mission's constraints use."""
    return mission.features()


MAX_CROSSING_LIMIT = 2 ** 53
"""The largest crossing limit a mission may give: the solvers hold limits in doubles,
which count integers exactly up to 2**53 (a JSON integer may have hundreds of digits,
and one beyond a double's range would crash the solve instead of being refused)."""


def _is_limit(value: Any) -> bool:
    return (isinstance(value, int) and not isinstance(value, bool)
            and 1 <= value <= MAX_CROSSING_LIMIT)


@dataclass(frozen=True)
class RoutingView:
    """The routing graph of a mission and its crossing limits (module docstring).

    ``graph``: the given graph minus the excluded edges and the edges at excluded
    nodes (the given graph itself when nothing is excluded); ``edges``: for each of
    its edges, the index of the same edge in the given graph; ``edge_limits``: one
    crossing limit per routing edge (``inf`` where none), or ``None`` when no edge
    has one.
    """

    graph: Any
    edges: np.ndarray
    edge_limits: np.ndarray | None

    def arc_limits(self) -> np.ndarray | None:
        """One limit per arc of ``graph`` (``graph.arc_*`` order: for an undirected
        graph the edges, then the same edges reversed), or ``None``."""
        if self.edge_limits is None:
            return None
        if self.graph.directed:
            return self.edge_limits
        return np.concatenate([self.edge_limits, self.edge_limits])

    def crossing_counts(self, path: Iterable[int]) -> np.ndarray:
        """How many times the node-index ``path`` crosses each edge of ``graph`` (edge
        index order); ``ValueError`` naming the first step that has no edge."""
        graph = self.graph
        position = _edge_positions(graph)
        counts = np.zeros(graph.m, dtype=np.int64)
        for a, b in itertools.pairwise(list(path)):
            edge = position.get((a, b) if graph.directed else (min(a, b), max(a, b)))
            if edge is None:
                ids = graph.node_ids
                raise ValueError(f"the path steps from {ids[a]!r} to {ids[b]!r} without "
                                 "an edge")
            counts[edge] += 1
        return counts

    def crossings_within_limits(self, path: Iterable[int]) -> str | None:
        """``None`` when the node-index ``path`` respects every limit, else a sentence
        naming the first edge driven too often (an independent count of the path)."""
        if self.edge_limits is None:
            return None
        try:
            counts = self.crossing_counts(path)
        except ValueError as error:
            return str(error)
        for edge in np.flatnonzero(counts > self.edge_limits).tolist():
            graph = self.graph
            ids = graph.node_ids
            u, v = ids[graph.edge_tails[edge]], ids[graph.edge_heads[edge]]
            return (f"edge {u!r}-{v!r} is driven {counts[edge]} times, above its limit of "
                    f"{int(self.edge_limits[edge])}")
        return None


def _edge_positions(graph: Any) -> dict[tuple[int, int], int]:
    """``(tail, head) -> edge index`` (``tail < head`` on an undirected graph)."""
    return {(int(t), int(h)): k for k, (t, h) in
            enumerate(zip(graph.edge_tails.tolist(), graph.edge_heads.tolist(), strict=True))}


def _edge_index(graph: Any, positions: dict[tuple[int, int], int], edge: Any,
                field: str, source: str | None) -> int:
    """The given graph's edge index of an ``(u, v)`` pair, or a clear error."""
    if not isinstance(edge, list | tuple) or len(edge) != 2:
        raise InputError("an edge must be a [u, v] pair of node ids", source=source,
                         field=field, value=edge)
    ends = []
    for node in edge:
        if isinstance(node, bool) or not isinstance(node, int | str) or node not in graph:
            raise InputError(f"unknown node{graph.node_hint(node)}", source=source,
                             field=field, value=node)
        ends.append(graph.index[node])
    key = (ends[0], ends[1]) if graph.directed else (min(ends), max(ends))
    if key not in positions:
        kind = "arc" if graph.directed else "edge"
        raise InputError(f"the graph has no {kind} {edge[0]!r}-{edge[1]!r}", source=source,
                         field=field, value=list(edge))
    return positions[key]


def validate_constraints(graph: Any, constraints: RouteConstraints, terminals: Iterable[Any],
                         source: str | None) -> RouteConstraints:
    """Check ``constraints`` against ``graph`` and the mission's terminals (start,
    destination, mandatory nodes, which can never be excluded); returns them with the
    graph's own node-id objects.  Contradictions (an excluded terminal, a limit on an
    excluded edge, an edge listed twice) are errors, never silently resolved."""
    if not isinstance(constraints, RouteConstraints):
        raise TypeError("constraints must be a RouteConstraints")
    if constraints == NO_CONSTRAINTS:  # every mission without any: no per-edge work
        return constraints
    terminals = set(terminals)
    nodes = []
    seen: set[Any] = set()
    for node in constraints.excluded_nodes:
        if isinstance(node, bool) or not isinstance(node, int | str) or node not in graph:
            raise InputError(f"unknown node{graph.node_hint(node)}", source=source,
                             field="excluded_nodes", value=node)
        node = graph.node_ids[graph.index[node]]
        if node in terminals:
            raise InputError("the start, the destination and the mandatory nodes cannot be "
                             "excluded", source=source, field="excluded_nodes", value=node)
        if node in seen:
            raise InputError("node listed twice", source=source, field="excluded_nodes",
                             value=node)
        seen.add(node)
        nodes.append(node)
    positions = (_edge_positions(graph)
                 if constraints.excluded_edges or constraints.edge_max_crossings else {})
    excluded: set[int] = set()
    edges = []
    for edge in constraints.excluded_edges:
        k = _edge_index(graph, positions, edge, "excluded_edges", source)
        if k in excluded:
            raise InputError("edge listed twice", source=source, field="excluded_edges",
                             value=list(edge))
        excluded.add(k)
        edges.append((graph.node_ids[graph.index[edge[0]]],
                      graph.node_ids[graph.index[edge[1]]]))
    if constraints.max_crossings is not None and not _is_limit(constraints.max_crossings):
        raise InputError("a crossing limit must be an integer from 1 to 2**53 (exclude the edge "
                         "instead of a limit of 0)", source=source, field="max_crossings",
                         value=constraints.max_crossings)
    limited: set[int] = set()
    limits = []
    for item in constraints.edge_max_crossings:
        if not isinstance(item, list | tuple) or len(item) != 3:
            raise InputError("expected [u, v, limit] triples", source=source,
                             field="edge_max_crossings", value=item)
        u, v, limit = item
        k = _edge_index(graph, positions, (u, v), "edge_max_crossings", source)
        if not _is_limit(limit):
            raise InputError(f"edge {u!r}-{v!r}: a crossing limit must be an integer "
                             "from 1 to 2**53", source=source, field="edge_max_crossings",
                             value=limit)
        if k in excluded:
            raise InputError(f"edge {u!r}-{v!r} is excluded and limited at once",
                             source=source, field="edge_max_crossings", value=list(item))
        if k in limited:
            raise InputError(f"edge {u!r}-{v!r} listed twice", source=source,
                             field="edge_max_crossings", value=list(item))
        limited.add(k)
        limits.append((graph.node_ids[graph.index[u]], graph.node_ids[graph.index[v]],
                       int(limit)))
    return RouteConstraints(tuple(nodes), tuple(edges), constraints.max_crossings,
                            tuple(limits))


def routing_view(graph: Any, constraints: RouteConstraints) -> RoutingView:
    """The :class:`RoutingView` of validated ``constraints`` on ``graph``."""
    m = graph.m
    keep = np.ones(m, dtype=bool)
    if constraints.excluded_nodes:
        banned = np.zeros(graph.n, dtype=bool)
        banned[[graph.index[v] for v in constraints.excluded_nodes]] = True
        keep &= ~(banned[graph.edge_tails] | banned[graph.edge_heads])
    positions = None
    if constraints.excluded_edges or constraints.edge_max_crossings:
        positions = _edge_positions(graph)
    for u, v in constraints.excluded_edges:
        keep[_edge_index(graph, positions, (u, v), "excluded_edges", None)] = False
    limits = None
    if constraints.has_crossing_limits:
        default = (np.inf if constraints.max_crossings is None
                   else float(constraints.max_crossings))
        limits = np.full(m, default)
        for u, v, limit in constraints.edge_max_crossings:
            limits[_edge_index(graph, positions, (u, v), "edge_max_crossings", None)] = limit
    edges = np.flatnonzero(keep)
    if edges.size == m:
        routing = graph
    else:
        routing = type(graph).from_arrays(graph.node_ids, graph.edge_tails[edges],
                                          graph.edge_heads[edges], graph.edge_weights[edges],
                                          directed=graph.directed, positions=graph.positions)
    edges.setflags(write=False)
    if limits is not None:
        limits = limits[edges]
        limits.setflags(write=False)
    return RoutingView(routing, edges, limits)


# -- JSON ---------------------------------------------------------------------------------

#: The keys of a mission or instance file that hold route constraints
#: (``excluded_area`` resolves to excluded nodes and edges against the graph:
#: :mod:`maneuver.problems.itinerary.areas`).
CONSTRAINT_KEYS = ("excluded_nodes", "excluded_edges", "max_crossings", "edge_max_crossings",
                   "excluded_area")


def constraints_from_dict(data: dict[str, Any], source: str | None) -> RouteConstraints:
    """The constraints among the keys of a mission or instance object (shapes only:
    the nodes and edges are checked against the graph by the mission)."""
    def listed(key: str) -> list[Any]:
        value = data.get(key, [])
        if not isinstance(value, list):
            raise InputError("must be a list", source=source, field=key,
                             value=type(value).__name__)
        return value

    nodes = listed("excluded_nodes")
    edges = listed("excluded_edges")
    limited = listed("edge_max_crossings")
    for edge in edges:
        if not isinstance(edge, list) or len(edge) != 2:
            raise InputError("an excluded edge must be a [u, v] pair", source=source,
                             field="excluded_edges", value=edge)
    for item in limited:
        if not isinstance(item, list) or len(item) != 3:
            raise InputError("expected [u, v, limit] triples", source=source,
                             field="edge_max_crossings", value=item)
        if not _is_limit(item[2]):
            raise InputError("a crossing limit must be an integer from 1 to 2**53 (omit "
                             "the edge for no limit)", source=source,
                             field="edge_max_crossings", value=item)
    limit = data.get("max_crossings")
    if "max_crossings" in data and not _is_limit(limit):
        shown = "null" if limit is None else limit  # InputError shows no None value
        raise InputError("a crossing limit must be an integer from 1 to 2**53 (omit the "
                         "key for no limit)", source=source, field="max_crossings",
                         value=shown)
    return RouteConstraints(tuple(nodes), tuple(tuple(e) for e in edges), limit,
                            tuple(tuple(item) for item in limited))


def constraints_to_dict(constraints: RouteConstraints) -> dict[str, Any]:
    """The file keys of ``constraints`` (only those in use)."""
    data: dict[str, Any] = {}
    if constraints.excluded_nodes:
        data["excluded_nodes"] = list(constraints.excluded_nodes)
    if constraints.excluded_edges:
        data["excluded_edges"] = [list(edge) for edge in constraints.excluded_edges]
    if constraints.max_crossings is not None:
        data["max_crossings"] = constraints.max_crossings
    if constraints.edge_max_crossings:
        data["edge_max_crossings"] = [list(item) for item in constraints.edge_max_crossings]
    return data
