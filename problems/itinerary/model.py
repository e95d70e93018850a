"""Graphs and missions of the itinerary problem (thesis §3.1, "Problem Formalization").

A mission is ``I = (start, dest, M)`` on a weighted graph ``G = (V, E)``: leave
``start``, pass by every node of ``M`` at least once in any order, reach ``dest``,
minimising the summed edge weights.  The thesis assumes an undirected connected
graph; directed graphs are supported too (the solvers only see the terminal cost
matrix, thesis §3.3.4), and feasibility is checked, not assumed.

:class:`Graph` keeps the user's node ids (ints or strings) for input and output,
and numpy index arrays for the hot loops (ARCHITECTURE.md, "Performance rules").
"""

from __future__ import annotations

import difflib
import hashlib
import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse

from maneuver.errors import InputError
from maneuver.problems.itinerary.constraints import (
    NO_CONSTRAINTS,
    RouteConstraints,
    RoutingView,
    routing_view,
    validate_constraints,
)
from maneuver.problems.itinerary.graph_input import (
    MAX_TOTAL_WEIGHT,
    NodeId,
    check_node_id,
    check_total_weight,
    check_weight,
)

if TYPE_CHECKING:  # networkx costs a large share of start-up; only two methods use it
    import networkx as nx

__all__ = ["MAX_TOTAL_WEIGHT", "Graph", "Mission", "NodeId"]


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def _cheapest_edges(tails: np.ndarray, heads: np.ndarray, weights: np.ndarray,
                    n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edges sorted by (tail, head), each pair once with its minimum weight.

    One stable sort of the integer key ``tail * n + head`` (``n**2`` fits an int64 for
    any graph that fits in memory) and a grouped minimum: what a three-key
    ``lexsort`` then "keep the first of each pair" gives, at a fraction of its cost on
    a large graph.
    """
    keys = tails * n + heads
    order = np.argsort(keys, kind="stable")
    keys, weights = keys[order], weights[order]
    if keys.size:
        starts = np.flatnonzero(np.concatenate([[True], keys[1:] != keys[:-1]]))
        keys, weights = keys[starts], np.minimum.reduceat(weights, starts)
    divisor = max(n, 1)  # no node, no edge
    return keys // divisor, keys % divisor, weights


class Graph:
    """An immutable weighted graph, directed or undirected (thesis §3.1).

    Node ids keep the order in which they were given; ``index`` maps each id to
    ``0..n-1`` and every array below speaks in those indices.  Parallel edges keep
    their minimum weight (only the cheapest can be on a shortest path); self loops
    are dropped (they never shorten a walk).  Weights must be finite and ``>= 0``;
    zero weights are kept and honoured by shortest paths.

    Edges are stored in a canonical order (sorted by tail then head index; for an
    undirected graph each edge once with ``tail < head``), so two graphs with the
    same nodes in the same order and the same edges have the same arrays and the same
    :meth:`fingerprint`, however their edges were listed.

    ``positions`` (``n x 2`` floats, optional) only serves drawing and file output; it
    is not part of the fingerprint since it changes no path cost.
    """

    __slots__ = ("__weakref__", "_fingerprint", "_index", "_node_ids", "arc_heads",
                 "arc_tails", "arc_weights", "directed", "edge_heads", "edge_tails",
                 "edge_weights", "out_indices", "out_indptr", "out_weights", "positions")

    def __init__(self, node_ids: Sequence[NodeId], tails: np.ndarray, heads: np.ndarray,
                 weights: np.ndarray, *, directed: bool = False,
                 positions: np.ndarray | None = None, source: str | None = None) -> None:
        """Build from index arrays; prefer :meth:`from_edges` or :meth:`from_arrays`."""
        ids = tuple(check_node_id(node, source) for node in node_ids)
        index: dict[NodeId, int] = {}
        for position, node in enumerate(ids):
            if node in index:
                raise InputError("duplicate node id", source=source, field="nodes", value=node)
            index[node] = position
        n = len(ids)
        tails = np.asarray(tails, dtype=np.int64).ravel()
        heads = np.asarray(heads, dtype=np.int64).ravel()
        weights = np.asarray(weights, dtype=np.float64).ravel()
        if not (tails.shape == heads.shape == weights.shape):
            raise ValueError("tails, heads and weights must have the same length")
        if tails.size and (min(tails.min(), heads.min()) < 0 or max(tails.max(), heads.max()) >= n):
            raise ValueError("edge endpoint index out of range 0..n-1")
        bad = ~np.isfinite(weights) | (weights < 0)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            edge = (ids[tails[k]], ids[heads[k]])
            raise InputError(f"edge {edge[0]!r}-{edge[1]!r}: weight must be finite and >= 0",
                             source=source, field="weight", value=float(weights[k]))

        keep = tails != heads
        tails, heads, weights = tails[keep], heads[keep], weights[keep] + 0.0  # -0.0 -> 0.0
        if not directed:
            tails, heads = np.minimum(tails, heads), np.maximum(tails, heads)
        tails, heads, weights = _cheapest_edges(tails, heads, weights, n)
        check_total_weight(weights, ids, tails, heads, source)

        self._node_ids = ids
        self._index = index
        self.directed = bool(directed)
        self.edge_tails = _readonly(tails)
        self.edge_heads = _readonly(heads)
        self.edge_weights = _readonly(weights)
        if directed:
            self.arc_tails, self.arc_heads, self.arc_weights = tails, heads, weights
        else:
            self.arc_tails = _readonly(np.concatenate([tails, heads]))
            self.arc_heads = _readonly(np.concatenate([heads, tails]))
            self.arc_weights = _readonly(np.concatenate([weights, weights]))
        order = np.argsort(self.arc_tails * n + self.arc_heads, kind="stable")
        self.out_indices = _readonly(self.arc_heads[order].copy())
        self.out_weights = _readonly(self.arc_weights[order].copy())
        self.out_indptr = _readonly(
            np.concatenate([[0], np.cumsum(np.bincount(self.arc_tails, minlength=n))]).astype(
                np.int64))
        if positions is not None:
            positions = np.array(positions, dtype=np.float64)
            if positions.shape != (n, 2) or not np.isfinite(positions).all():
                raise InputError(f"positions must be {n} finite (x, y) pairs",
                                 source=source, field="pos", value=positions.shape)
            positions = _readonly(positions)
        self.positions = positions
        self._fingerprint: str | None = None

    # -- constructors -----------------------------------------------------------------

    @classmethod
    def from_arrays(cls, node_ids: Sequence[NodeId], tails: Any, heads: Any, weights: Any, *,
                    directed: bool = False, positions: Any = None,
                    source: str | None = None) -> Graph:
        """Build from node ids and edge index arrays (vectorised; used by generators)."""
        return cls(node_ids, np.asarray(tails), np.asarray(heads), np.asarray(weights),
                   directed=directed, positions=positions, source=source)

    @classmethod
    def from_edges(cls, nodes: Iterable[NodeId] | None,
                   edges: Iterable[tuple[NodeId, NodeId, float]], *, directed: bool = False,
                   positions: Any = None, source: str | None = None) -> Graph:
        """Build from node ids and ``(u, v, weight)`` triples.

        ``nodes`` fixes the node order; an edge naming a node not listed is an error
        (it is most likely a typo).  With ``nodes=None`` the nodes are taken from the
        edges in order of first appearance.
        """
        infer = nodes is None
        node_list: list[NodeId] = [] if infer else [check_node_id(v, source) for v in nodes]
        index: dict[NodeId, int] = {}
        for position, node in enumerate(node_list):
            if node in index:
                raise InputError("duplicate node id", source=source, field="nodes", value=node)
            index[node] = position
        tails: list[int] = []
        heads: list[int] = []
        weights: list[float] = []
        for item in edges:
            try:
                u, v, w = item
            except (TypeError, ValueError):
                raise InputError("an edge must be a (u, v, weight) triple",
                                 source=source, field="edges", value=item) from None
            ends = []
            for end in (u, v):
                end = check_node_id(end, source, "edges")
                if end not in index:
                    if not infer:
                        raise InputError(f"edge {u!r}-{v!r} names an unknown node",
                                         source=source, field="edges", value=end)
                    index[end] = len(node_list)
                    node_list.append(end)
                ends.append(index[end])
            tails.append(ends[0])
            heads.append(ends[1])
            weights.append(check_weight(w, (u, v), source))
        return cls(node_list, np.array(tails, dtype=np.int64), np.array(heads, dtype=np.int64),
                   np.array(weights, dtype=np.float64), directed=directed, positions=positions,
                   source=source)

    @classmethod
    def from_networkx(cls, graph: nx.Graph, weight: str = "weight",
                      source: str | None = None) -> Graph:
        """Build from a networkx (Di)(Multi)Graph whose edges all carry ``weight``.

        A node attribute ``pos`` (an ``(x, y)`` pair) on every node becomes
        :attr:`positions`.  A missing weight is an error, not a silent ``1``.
        """
        edges = []
        for u, v, data in graph.edges(data=True):
            if weight not in data:
                raise InputError(f"edge {u!r}-{v!r} has no {weight!r} attribute",
                                 source=source, field=weight)
            edges.append((u, v, data[weight]))
        positions = None
        pos = [data.get("pos") for _, data in graph.nodes(data=True)]
        if pos and all(p is not None for p in pos):
            try:
                positions = np.array(pos, dtype=np.float64)
            except (TypeError, ValueError):
                raise InputError("node attribute 'pos' must be an (x, y) pair on every node",
                                 source=source, field="pos") from None
        return cls.from_edges(list(graph.nodes), edges, directed=graph.is_directed(),
                              positions=positions, source=source)

    def to_networkx(self) -> nx.Graph:
        """A networkx ``Graph``/``DiGraph`` with attribute ``weight`` (and ``pos``).

        networkx is imported here, not with the module: a solve that never converts
        does not pay its import time.
        """
        import networkx as nx

        graph: nx.Graph = nx.DiGraph() if self.directed else nx.Graph()
        if self.positions is None:
            graph.add_nodes_from(self._node_ids)
        else:
            graph.add_nodes_from((node, {"pos": (float(x), float(y))})
                                 for node, (x, y) in zip(self._node_ids, self.positions,
                                                         strict=True))
        ids = self._node_ids
        graph.add_weighted_edges_from(
            (ids[t], ids[h], float(w))
            for t, h, w in zip(self.edge_tails, self.edge_heads, self.edge_weights, strict=True))
        return graph

    # -- views --------------------------------------------------------------------------

    @property
    def node_ids(self) -> tuple[NodeId, ...]:
        """Node ids in input order; ``node_ids[i]`` is the node of index ``i``."""
        return self._node_ids

    @property
    def index(self) -> dict[NodeId, int]:
        """Node id -> index ``0..n-1`` (a copy would be costly: do not mutate it)."""
        return self._index

    @property
    def n(self) -> int:
        """Number of nodes."""
        return len(self._node_ids)

    @property
    def m(self) -> int:
        """Number of edges (each undirected edge once)."""
        return int(self.edge_tails.size)

    def __len__(self) -> int:
        return self.n

    def __contains__(self, node: object) -> bool:
        return not isinstance(node, bool) and node in self._index

    def __repr__(self) -> str:
        kind = "directed" if self.directed else "undirected"
        return f"Graph({kind}, n={self.n}, m={self.m}, fingerprint={self.fingerprint()[:12]})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Graph):
            return NotImplemented
        return self.fingerprint() == other.fingerprint()

    def __hash__(self) -> int:
        return hash(self.fingerprint())

    def __reduce__(self) -> tuple[Any, ...]:
        return (_rebuild_graph, (self._node_ids, self.edge_tails, self.edge_heads,
                                 self.edge_weights, self.directed, self.positions))

    def adjacency_matrix(self, weighted: bool = True) -> scipy.sparse.csr_array:
        """Sparse ``n x n`` matrix of arcs (both directions when undirected).

        With ``weighted=True`` entries are weights and zero-weight arcs are kept as
        *explicit* zeros, which ``scipy.sparse.csgraph`` treats as edges; do not call
        ``eliminate_zeros()`` on it.  ``weighted=False`` gives the 0/1 matrix ``A`` of
        thesis §3.1 used by the GCN (§3.2.2).
        """
        data = self.out_weights if weighted else np.ones(self.out_indices.size)
        return scipy.sparse.csr_array(
            (data.copy(), self.out_indices.copy(), self.out_indptr.copy()),
            shape=(self.n, self.n))

    def neighbours(self, i: int) -> np.ndarray:
        """Out-neighbour indices of node index ``i``."""
        return self.out_indices[self.out_indptr[i]:self.out_indptr[i + 1]]

    def fingerprint(self) -> str:
        """SHA-256 hex of the canonical form: direction, typed node ids in order, edges.

        Node order is part of it because everything cached per graph (shortest paths,
        model checkpoints) is indexed by node index.
        """
        if self._fingerprint is None:
            digest = hashlib.sha256(b"maneuver.graph.v1\0")
            digest.update(b"directed\0" if self.directed else b"undirected\0")
            typed = [["int", v] if isinstance(v, int) else ["str", v] for v in self._node_ids]
            digest.update(json.dumps(typed, separators=(",", ":")).encode())
            digest.update(b"\0")
            digest.update(self.edge_tails.astype("<i8").tobytes())
            digest.update(self.edge_heads.astype("<i8").tobytes())
            digest.update(self.edge_weights.astype("<f8").tobytes())
            self._fingerprint = digest.hexdigest()
        return self._fingerprint

    def node_hint(self, node: object) -> str:
        """A hint for an unknown id: the same id in the other type, or a close match."""
        if isinstance(node, int) and not isinstance(node, bool) and str(node) in self._index:
            return f"; did you mean {str(node)!r} (a string)?"
        if isinstance(node, str):
            try:
                as_int = int(node)
            except ValueError:
                as_int = None
            if as_int is not None and as_int in self._index:
                return f"; did you mean {as_int} (an integer)?"
            names = [v for v in self._node_ids if isinstance(v, str)]
            folded = [v for v in names if v.casefold() == node.casefold()]
            close = folded or difflib.get_close_matches(node, names, n=1)
            if close:
                return f"; did you mean {close[0]!r}?"
        return ""


def _rebuild_graph(node_ids: tuple[NodeId, ...], tails: np.ndarray, heads: np.ndarray,
                   weights: np.ndarray, directed: bool, positions: np.ndarray | None) -> Graph:
    """Unpickle a :class:`Graph` (jobs sent to executor processes carry graphs)."""
    return Graph(node_ids, tails, heads, weights, directed=directed, positions=positions)


def _resolve(graph: Graph, node: Any, field_name: str, source: str | None) -> NodeId:
    """Return the graph's own id object for ``node`` or raise a helpful InputError."""
    if isinstance(node, bool) or not isinstance(node, int | str | np.integer):
        raise InputError("a node id must be an integer or a string",
                         source=source, field=field_name, value=node)
    if node not in graph:
        raise InputError(f"unknown node{graph.node_hint(node)}",
                         source=source, field=field_name, value=node)
    return graph.node_ids[graph.index[node]]


@dataclass(frozen=True)
class Mission:
    """A problem instance ``I = (start, dest, M)`` on a graph (thesis §3.1).

    ``mandatory`` keeps exactly what the user gave (order included).  ``start == dest``
    is allowed (a tour).  A mandatory node equal to ``start`` or ``dest`` is allowed and
    trivially visited, so solvers work on :attr:`required_indices`: the mandatory
    indices minus start and dest, in the given order.  ``name`` is an optional label
    carried by mission files; it does not take part in equality.

    Construction validates (start/dest/mandatory must be nodes, no duplicates);
    :meth:`create` does the same and lets errors name the file they came from.

    ``constraints`` (thesis §7.2, future work 1) excludes nodes and edges and limits
    how often an edge is crossed (:mod:`maneuver.problems.itinerary.constraints`).
    ``graph`` stays the graph as given; the walk may only use :attr:`routing_graph`
    (the same nodes, without the excluded edges), on which every shortest path and
    every solver runs.  ``origin``: where a mission read from a map came from
    (``{"map": what the reader did, "snapped": the points given as coordinates and the
    nodes they became}``), copied into the result's ``stats``.
    """

    graph: Graph
    start: NodeId
    dest: NodeId
    mandatory: tuple[NodeId, ...] = ()
    name: str | None = field(default=None, compare=False)
    constraints: RouteConstraints = NO_CONSTRAINTS
    origin: dict[str, Any] | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        start, dest, mandatory = _validate(self.graph, self.start, self.dest, self.mandatory,
                                           None)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "dest", dest)
        object.__setattr__(self, "mandatory", mandatory)
        object.__setattr__(self, "constraints", validate_constraints(
            self.graph, self.constraints, (start, dest, *mandatory), None))

    @classmethod
    def create(cls, graph: Graph, start: Any, dest: Any, mandatory: Iterable[Any] = (),
               source: str | None = None, name: str | None = None,
               constraints: RouteConstraints = NO_CONSTRAINTS,
               origin: dict[str, Any] | None = None) -> Mission:
        """Validate and build; errors carry ``source`` (a file name) and the field."""
        start, dest, mandatory = _validate(graph, start, dest, mandatory, source)
        constraints = validate_constraints(graph, constraints, (start, dest, *mandatory),
                                           source)
        return cls(graph, start, dest, mandatory, name, constraints, origin)

    @cached_property
    def routing(self) -> RoutingView:
        """The routing graph, its edges in the given graph and the crossing limits."""
        return routing_view(self.graph, self.constraints)

    @property
    def routing_graph(self) -> Graph:
        """The graph the walk may use: :attr:`graph` itself without constraints."""
        if not self.constraints:
            return self.graph
        return self.routing.graph

    def features(self) -> tuple[str, ...]:
        """The route-constraint features this mission uses (``ProblemSpec.instance_features``:
        a stack whose solver does not support one refuses the mission)."""
        return self.constraints.features()

    @cached_property
    def start_index(self) -> int:
        """Index of ``start`` in the graph."""
        return self.graph.index[self.start]

    @cached_property
    def dest_index(self) -> int:
        """Index of ``dest`` in the graph."""
        return self.graph.index[self.dest]

    @cached_property
    def mandatory_indices(self) -> np.ndarray:
        """Indices of ``mandatory`` as given (int64, read-only)."""
        index = self.graph.index
        return _readonly(np.array([index[v] for v in self.mandatory], dtype=np.int64))

    @cached_property
    def required_indices(self) -> np.ndarray:
        """Mandatory indices that still need a visit: ``mandatory`` minus start and dest."""
        ends = (self.start_index, self.dest_index)
        return _readonly(np.array([i for i in self.mandatory_indices if i not in ends],
                                  dtype=np.int64))

    @property
    def k(self) -> int:
        """Number of required mandatory nodes (the size of the ordering problem)."""
        return int(self.required_indices.size)


def _validate(graph: Graph, start: Any, dest: Any, mandatory: Any,
              source: str | None) -> tuple[NodeId, NodeId, tuple[NodeId, ...]]:
    if not isinstance(graph, Graph):
        raise TypeError(f"graph must be a maneuver Graph, not {type(graph).__name__}")
    start = _resolve(graph, start, "start", source)
    dest = _resolve(graph, dest, "dest", source)
    if isinstance(mandatory, str | bytes | dict) or not isinstance(mandatory, Iterable):
        raise InputError("mandatory must be a list of node ids",
                         source=source, field="mandatory", value=mandatory)
    resolved: list[NodeId] = []
    seen: set[NodeId] = set()
    for node in mandatory:
        node = _resolve(graph, node, "mandatory", source)
        if node in seen:
            raise InputError("duplicate mandatory node", source=source, field="mandatory",
                             value=node)
        seen.add(node)
        resolved.append(node)
    return start, dest, tuple(resolved)
