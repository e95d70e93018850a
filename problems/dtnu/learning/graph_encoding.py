"""A DTNU at a d-OR node as a graph with node and edge features (thesis §6.2.4, Figure 6.5).

The thesis converts the DTNU ``Γ = (A, U, C, L)`` of a d-OR node into a graph
``G = (K, E)``: times made relative to the node's current time ``t`` and divided by
the largest interval bound ``d_max``; one node per timepoint (*controllable* or
*uncontrollable* feature); an *intermediary* node per disjunction of the constraints
and of the contingency links; a *WAIT* node; edges carrying one of 10 distance
classes and edge-type features (constraint, disjunction, contingency link) plus a
*negative directional sign* distinguishing lower from upper bounds.  The text leaves
the exact wiring open; this module fixes it as follows (every choice is the
encoding's contract with the trained models: changing one needs retraining).

**What is encoded.**  The remaining problem of the search state (thesis §6.2.3.5):
the controllables not scheduled yet, the uncontrollables that have not occurred,
the propagated constraints ``C'`` (:attr:`DtnuState.constraints`, which mention only
timepoints still to place) and one contingency relation per uncontrollable still to
occur: ``u - a ∈ ∪ [x_i, y_i]`` while its activator ``a`` is unscheduled, or, once
activated, ``u ∈ B`` (its possible occurrence times, :attr:`DtnuState.activated`).
A root DTNU is encoded as the search's root state (:func:`encode_dtnu`: compiled at
time 0 and reduced as the search reduces it), so a training example and the first
d-OR node of a search give the same graph.

**Relative times, d_max.**  Absolute values (unary conjuncts ``v ∈ [x, y]``,
activation times ``B``) become ``x - t``; differences are already relative.
``d_max`` is the largest finite ``|value|`` (1 if there is none); every value is
divided by it, so it lies in ``[-1, 1]`` (Figure 6.5: ``d_max = 3``).

**Unary conjuncts and "now".**  ``v ∈ [x, y]`` is the difference ``v - now ∈ [x, y]``
and its edges join ``v`` to the WAIT node: the thesis lists only timepoint,
intermediary and WAIT nodes, and the WAIT node is the one that stands for the
passing of time from the current instant (waiting moves ``now``).  Activated
uncontrollables ``u ∈ B`` are wired the same way.

**Edges of one relation** ``later - earlier ∈ [x, y]`` (``earlier`` = WAIT for a
unary one), in the distance-graph reading: the *upper* edge ``earlier → later``
carries ``y`` (``later <= earlier + y``), the *lower* edge ``later → earlier``
carries ``x`` with the ``lower_bound`` flag set (the negative directional sign:
``earlier <= later - x``).  A binary relation is first oriented so that
``x + y >= 0`` (``a2 - u1 ∈ [0, 1]`` rather than ``u1 - a2 ∈ [-1, 0]``), which is the
form the thesis writes and makes lower bounds mostly the small, non-negative side;
ties keep the search's index order.  A relation that is one conjunct of a constraint
with several (a disjunction), or one interval of a link with several, goes through
the disjunction's intermediary node ``D``: ``earlier → D → later`` for the upper
bound and ``later → D → earlier`` for the lower one, both edges with the bound's
class and the ``disjunction`` flag.  Messages therefore flow both ways along every
relation, and through ``D`` between every pair of its members.

**Edge features** (:data:`EDGE_FEATURES`): the distance class one-hot, ``class =
min(9, floor(10 |value| / d_max))`` (``0: [0, 0.1) ... 9: [0.9, 1]``, §6.2.4.1);
``lower_bound``; ``negative`` (the value is below 0: relative times of the past,
or a difference bound of a flipped side); the types ``constraint``,
``contingency_link``, ``disjunction``.

**Infinite bounds** give no edge (in the distance graph an infinite weight is no
constraint): ``v - w ∈ [x, +inf)`` keeps only its lower edge.  A conjunct with both
bounds infinite always holds, so its constraint is always satisfied and is left out.

**Node features** (:data:`NODE_FEATURES`): ``controllable``, ``uncontrollable``,
``constraint_disjunction``, ``link_disjunction``, ``wait``, ``activated`` (an
uncontrollable whose activator has been executed).  Node order: unscheduled
controllables, then waiting uncontrollables (both in the DTNU's timepoint order),
the WAIT node, then intermediary nodes (constraints in sorted order, then links).

**Active nodes** (§6.2.4): the unscheduled controllables and WAIT; ``active_names``
lists their names in node order, ``None`` for WAIT.  The encoding is deterministic.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from maneuver.plugins.backends.temporal.time_values import Time
from maneuver.problems.dtnu.model import DTNU
from maneuver.problems.dtnu.solvers.ordering import DecisionView
from maneuver.problems.dtnu.solvers.propagation import Propagator
from maneuver.problems.dtnu.solvers.state import (
    UNARY,
    Bound,
    CompiledDtnu,
    DtnuState,
    compile_dtnu,
    finite,
)

#: Distance classes of a normalized value (thesis §6.2.4.1).
N_CLASSES = 10

NODE_FEATURES = ("controllable", "uncontrollable", "constraint_disjunction",
                 "link_disjunction", "wait", "activated")
EDGE_FEATURES = (*(f"class_{k}" for k in range(N_CLASSES)), "lower_bound", "negative",
                 "constraint", "contingency_link", "disjunction")
NODE_FEATURE_COUNT = len(NODE_FEATURES)
EDGE_FEATURE_COUNT = len(EDGE_FEATURES)

_NODE = {name: i for i, name in enumerate(NODE_FEATURES)}
_EDGE = {name: i for i, name in enumerate(EDGE_FEATURES)}

#: Marks the WAIT node as a relation's ``earlier`` side ("now").
NOW = -2

CONSTRAINT, LINK = "constraint", "contingency_link"


@dataclass(frozen=True, eq=False)
class GraphArrays:
    """One graph: ``node_features (K, Fn)`` float32, ``edge_index (2, E)`` int64 (row 0
    the source, row 1 the target of each message), ``edge_features (E, Fe)`` float32,
    ``active (K,)`` bool, and ``active_names`` (one per active node, in node order:
    the controllable's name, ``None`` for WAIT)."""

    node_features: np.ndarray
    edge_index: np.ndarray
    edge_features: np.ndarray
    active: np.ndarray
    active_names: list[str | None]

    @property
    def n_nodes(self) -> int:
        return int(self.node_features.shape[0])

    @property
    def n_edges(self) -> int:
        return int(self.edge_index.shape[1])

    def key(self) -> bytes:
        """A digest of the arrays and active names: equal graphs, equal keys (the
        prediction cache of :mod:`.mpnn_order` is keyed by it)."""
        digest = hashlib.blake2b(digest_size=20)
        for array in (self.node_features, self.edge_index, self.edge_features, self.active):
            digest.update(str(array.shape).encode())
            digest.update(np.ascontiguousarray(array).tobytes())
        digest.update(repr(self.active_names).encode())
        return digest.digest()


@dataclass(frozen=True)
class Relation:
    """``later - earlier ∈ [lower, upper]`` over state indices (``earlier = NOW``: the
    current instant), times relative to the node's time in the search's units."""

    later: int
    earlier: int
    lower: Bound
    upper: Bound


@dataclass(frozen=True)
class RelationGroup:
    """A constraint (the disjunction of its relations) or one contingency link (the
    union of its intervals); ``kind`` is :data:`CONSTRAINT` or :data:`LINK`."""

    kind: str
    relations: tuple[Relation, ...]


def _oriented(relation: Relation) -> Relation:
    """A binary relation with ``lower + upper >= 0`` (see the module docstring)."""
    if relation.earlier == NOW:
        return relation
    if relation.lower + relation.upper < 0:
        return Relation(relation.earlier, relation.later, -relation.upper, -relation.lower)
    return relation


def _always_true(relation: Relation) -> bool:
    return not finite(relation.lower) and not finite(relation.upper) \
        and relation.lower < 0 < relation.upper


def relation_groups(compiled: CompiledDtnu, state: DtnuState) -> list[RelationGroup]:
    """The constraints ``C'`` and the contingency relations of ``state``, relative to
    ``state.time``, oriented, in the encoding's deterministic order."""
    if state.constraints is None:
        raise ValueError("a violated DTNU node (C' holds a violated constraint) has no "
                         "graph encoding: the search never orders its children")
    t = state.time
    groups: list[RelationGroup] = []
    for constraint in sorted(state.constraints, key=sorted):
        relations = []
        for later, earlier, lower, upper in sorted(constraint):
            if earlier == UNARY:
                relation = Relation(later, NOW, lower - t, upper - t)
            else:
                relation = _oriented(Relation(later, earlier, lower, upper))
            relations.append(relation)
        if any(_always_true(r) for r in relations):
            continue
        groups.append(RelationGroup(CONSTRAINT, tuple(relations)))
    activation = state.activation()
    for u in sorted(state.waiting):
        pieces = activation.get(u)
        activator = compiled.link_activator.get(u)
        if pieces is not None or activator is None or activator not in state.unscheduled:
            if pieces is None:  # not activated but no activator to place: occurrence unknown
                continue
            relations = tuple(Relation(u, NOW, low - t, high - t) for low, high in pieces)
        else:
            relations = tuple(_oriented(Relation(u, activator, low, high))
                              for low, high in compiled.link_intervals[u])
        relations = tuple(r for r in relations if not _always_true(r))
        if relations:
            groups.append(RelationGroup(LINK, relations))
    return groups


def largest_bound(groups: Iterable[RelationGroup]) -> Bound:
    """``d_max``: the largest finite ``|value|`` of the relations (1 if none, or 0)."""
    largest: Bound = 0
    for group in groups:
        for relation in group.relations:
            for value in (relation.lower, relation.upper):
                if finite(value) and abs(value) > largest:
                    largest = abs(value)
    return largest if largest else 1


def distance_class(value: Bound, d_max: Bound) -> int:
    """``min(9, floor(10 |value| / d_max))`` computed exactly on the search's integer
    units (a float product could put 0.7 in class 6)."""
    if isinstance(value, int) and isinstance(d_max, int):
        return min(N_CLASSES - 1, (N_CLASSES * abs(value)) // d_max)
    return min(N_CLASSES - 1, int(N_CLASSES * abs(Fraction(value)) / Fraction(d_max)))


def normalized_groups(compiled: CompiledDtnu, state: DtnuState,
                      ) -> list[tuple[str, tuple[tuple[str, str | None, float, float], ...]]]:
    """The normalized DTNU (Figure 6.5's ``γ'``): per group, ``(later, earlier or None
    for now, lower / d_max, upper / d_max)`` with timepoint names; for tests and
    inspection."""
    groups = relation_groups(compiled, state)
    d_max = largest_bound(groups)
    names = compiled.names

    def name(index: int) -> str | None:
        return None if index == NOW else names[index]

    return [(group.kind, tuple((name(r.later), name(r.earlier), float(r.lower / d_max),
                                float(r.upper / d_max)) for r in group.relations))
            for group in groups]


class _Builder:
    """Accumulates nodes and edges in order."""

    def __init__(self, d_max: Bound) -> None:
        self.d_max = d_max
        self.nodes: list[int] = []  # one feature index per node (plus extras)
        self.extra: list[int | None] = []
        self.sources: list[int] = []
        self.targets: list[int] = []
        self.edges: list[tuple[int, bool, bool, str, bool]] = []

    def node(self, feature: str, extra: str | None = None) -> int:
        self.nodes.append(_NODE[feature])
        self.extra.append(None if extra is None else _NODE[extra])
        return len(self.nodes) - 1

    def edge(self, source: int, target: int, value: Bound, lower: bool, kind: str,
             through: bool) -> None:
        self.sources.append(source)
        self.targets.append(target)
        self.edges.append((distance_class(value, self.d_max), lower, value < 0, kind, through))

    def relation(self, later: int, earlier: int, lower: Bound, upper: Bound, kind: str,
                 via: int | None) -> None:
        for value, is_lower, start, end in ((upper, False, earlier, later),
                                            (lower, True, later, earlier)):
            if not finite(value):
                continue
            if via is None:
                self.edge(start, end, value, is_lower, kind, False)
            else:
                self.edge(start, via, value, is_lower, kind, True)
                self.edge(via, end, value, is_lower, kind, True)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        nodes = np.zeros((len(self.nodes), NODE_FEATURE_COUNT), dtype=np.float32)
        rows = np.arange(len(self.nodes))
        nodes[rows, self.nodes] = 1.0
        for row, extra in enumerate(self.extra):
            if extra is not None:
                nodes[row, extra] = 1.0
        edge_index = np.array([self.sources, self.targets], dtype=np.int64).reshape(2, -1)
        edges = np.zeros((len(self.edges), EDGE_FEATURE_COUNT), dtype=np.float32)
        for row, (klass, lower, negative, kind, through) in enumerate(self.edges):
            edges[row, klass] = 1.0
            edges[row, _EDGE["lower_bound"]] = float(lower)
            edges[row, _EDGE["negative"]] = float(negative)
            edges[row, _EDGE[kind]] = 1.0
            edges[row, _EDGE["disjunction"]] = float(through)
        return nodes, edge_index, edges


def encode_state(compiled: CompiledDtnu, state: DtnuState) -> GraphArrays:
    """The graph of the DTNU node ``state`` of a search on ``compiled``."""
    groups = relation_groups(compiled, state)
    builder = _Builder(largest_bound(groups))
    controllables = sorted(state.unscheduled)
    activated = {u for u, _ in state.activated}
    node_of: dict[int, int] = {}
    for a in controllables:
        node_of[a] = builder.node("controllable")
    for u in sorted(state.waiting):
        node_of[u] = builder.node("uncontrollable", "activated" if u in activated else None)
    node_of[NOW] = builder.node("wait")
    for group in groups:
        via = None
        if len(group.relations) > 1:
            via = builder.node("constraint_disjunction" if group.kind == CONSTRAINT
                               else "link_disjunction")
        for r in group.relations:
            builder.relation(node_of[r.later], node_of[r.earlier], r.lower, r.upper,
                             group.kind, via)
    node_features, edge_index, edge_features = builder.arrays()
    active = np.zeros(len(builder.nodes), dtype=bool)
    active[: len(controllables)] = True
    active[node_of[NOW]] = True
    names: list[str | None] = [compiled.names[a] for a in controllables]
    names.append(None)
    return GraphArrays(node_features, edge_index, edge_features, active, names)


def encode_view(view: DecisionView) -> GraphArrays:
    """The graph of a d-OR node as the search's child order sees it."""
    return encode_state(view.compiled, view.state)


def root_state(compiled: CompiledDtnu) -> DtnuState:
    """The search's root DTNU node (``RtdcTreeProblem.root``): nothing placed, ``C'``
    reduced at the start time (the instance's constraints if that finds one violated,
    so that a dead instance still has a graph)."""
    reduced, _, _ = Propagator(compiled).reduce(compiled.constraints, {},
                                                compiled.start_time, {})
    return DtnuState(time=compiled.start_time,
                     unscheduled=frozenset(range(compiled.n_controllables)),
                     waiting=frozenset(range(compiled.n_controllables, compiled.n_timepoints)),
                     activated=(),
                     constraints=reduced if reduced is not None else compiled.constraints)


def encode_dtnu(dtnu: DTNU, start_time: Time = Fraction(0)) -> GraphArrays:
    """The graph of ``dtnu`` at its root d-OR node (current time ``start_time``, 0 by
    default), equal to the encoding of the search's first d-OR node."""
    compiled = compile_dtnu(dtnu, start_time)
    return encode_state(compiled, root_state(compiled))
