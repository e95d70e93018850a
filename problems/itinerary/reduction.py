"""From a mission to the terminal cost matrix and back (thesis §3.3.4).

Solving ``(start, dest, M)`` reduces to ordering the required mandatory nodes: the
walk is the concatenation of shortest paths through them.  This module builds the
matrix ``C`` of :mod:`maneuver.problems.itinerary.terminals` (terminal ``0`` = start,
``1..k`` = required mandatory nodes, ``k + 1`` = destination), expands an order of
terminals back into a node path, and says in words why an instance is infeasible
before any solver sees an ``inf``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.shortest_paths import ShortestPaths
from maneuver.problems.itinerary.terminals import check_order


def terminal_nodes(mission: Mission) -> np.ndarray:
    """Node indices of the terminals: ``[start, *required_indices, dest]`` (int64)."""
    return np.array([mission.start_index, *mission.required_indices.tolist(),
                     mission.dest_index], dtype=np.int64)


def terminal_costs(mission: Mission, sp: ShortestPaths) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(terminals, C)`` with ``C = sp.dist[np.ix_(terminals, terminals)]``.

    ``C`` is ``(k + 2) x (k + 2)``, may be asymmetric (directed graphs) and holds
    ``inf`` only when :func:`check_feasible` reports a reason.
    """
    _check_same_graph(mission, sp)
    terminals = terminal_nodes(mission)
    return terminals, sp.dist[np.ix_(terminals, terminals)]


def expand_order(mission: Mission, sp: ShortestPaths, order: Sequence[int]) -> list[int]:
    """Node index path ``start .. dest`` for an order of terminal indices ``1..k``."""
    _check_same_graph(mission, sp)
    terminals = terminal_nodes(mission)
    k = terminals.size - 2
    check_order(np.empty((k + 2, k + 2)), order)
    return sp.walk([int(terminals[t]) for t in (0, *order, k + 1)])


def check_feasible(mission: Mission, sp: ShortestPaths) -> str | None:
    """A human reason why no walk solves ``mission``, or ``None`` when one exists.

    A walk exists exactly when the start reaches every required node, every required
    node reaches the destination, and any two required nodes are ordered by
    reachability (one reaches the other); otherwise two of them lie on diverging
    branches of a directed graph and no single walk can visit both.  On a connected
    undirected graph (the thesis' setting, §3.1) every instance is feasible.
    """
    _check_same_graph(mission, sp)
    ids = mission.graph.node_ids
    s, d = mission.start_index, mission.dest_index
    required = mission.required_indices
    dist = sp.dist
    for m in required:
        if not np.isfinite(dist[s, m]):
            return f"mandatory node {ids[m]!r} cannot be reached from start {ids[s]!r}"
    for m in required:
        if not np.isfinite(dist[m, d]):
            return f"destination {ids[d]!r} cannot be reached from mandatory node {ids[m]!r}"
    if not np.isfinite(dist[s, d]):
        return f"destination {ids[d]!r} cannot be reached from start {ids[s]!r}"
    if required.size > 1:
        block = np.isfinite(dist[np.ix_(required, required)])
        unordered = ~(block | block.T)
        if unordered.any():
            a, b = np.argwhere(unordered)[0]
            return (f"mandatory nodes {ids[required[a]]!r} and {ids[required[b]]!r} cannot "
                    "both be visited: neither can be reached from the other")
    return None


def _check_same_graph(mission: Mission, sp: ShortestPaths) -> None:
    if sp.fingerprint != mission.graph.fingerprint():
        raise ValueError("these shortest paths were computed for another graph")
