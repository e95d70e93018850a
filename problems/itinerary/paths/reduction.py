"""From a mission to the terminal cost matrix and back (thesis §3.3.4).

Solving ``(start, dest, M)`` reduces to ordering the required mandatory nodes: the
walk is the concatenation of shortest paths through them.  This module builds the
matrix ``C`` of :mod:`maneuver.problems.itinerary.paths.terminals` (terminal ``0`` = start,
``1..k`` = required mandatory nodes, ``k + 1`` = destination), expands an order of
terminals back into a node path, and says in words why an instance is infeasible
before any solver sees an ``inf``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.paths.path_table import PathTable
from maneuver.problems.itinerary.paths.terminals import check_order


def terminal_nodes(mission: Mission) -> np.ndarray:
    """Node indices of the terminals: ``[start, *required_indices, dest]`` (int64)."""
    return np.array([mission.start_index, *mission.required_indices.tolist(),
                     mission.dest_index], dtype=np.int64)


def terminal_costs(mission: Mission, sp: PathTable) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(terminals, C)`` with ``C = sp.costs(terminals, terminals)``.

    ``C`` is ``(k + 2) x (k + 2)``, may be asymmetric (directed graphs) and holds
    ``inf`` only when :func:`check_feasible` reports a reason.  Only the terminals'
    rows are read, so ``sp`` may be the single-source table of a large graph.
    """
    _check_same_graph(mission, sp)
    terminals = terminal_nodes(mission)
    return terminals, sp.costs(terminals, terminals)


def expand_order(mission: Mission, sp: PathTable, order: Sequence[int]) -> list[int]:
    """Node index path ``start .. dest`` for an order of terminal indices ``1..k``."""
    _check_same_graph(mission, sp)
    terminals = terminal_nodes(mission)
    k = terminals.size - 2
    check_order(np.empty((k + 2, k + 2)), order)
    return sp.walk([int(terminals[t]) for t in (0, *order, k + 1)])


def check_feasible(mission: Mission, sp: PathTable,
                   costs: np.ndarray | None = None) -> str | None:
    """A human reason why no walk solves ``mission``, or ``None`` when one exists.

    A walk exists exactly when the start reaches every required node, every required
    node reaches the destination, and any two required nodes are ordered by
    reachability (one reaches the other); otherwise two of them lie on diverging
    branches of a directed graph and no single walk can visit both.  On a connected
    undirected graph (the thesis' setting, §3.1) every instance is feasible.

    ``costs``: the terminal matrix of :func:`terminal_costs` when the caller has it
    (the preparation does), so that it is not gathered twice; read from ``sp`` else.
    """
    _check_same_graph(mission, sp)
    ids = mission.graph.node_ids
    s, d = mission.start_index, mission.dest_index
    required = mission.required_indices
    k = required.size
    if costs is None:
        costs = sp.costs(terminal_nodes(mission), terminal_nodes(mission))
    elif costs.shape != (k + 2, k + 2):
        raise ValueError(f"expected the {k + 2} x {k + 2} terminal matrix, got {costs.shape}")
    # terminal t: 0 = start, 1..k = required, k + 1 = dest
    finite = np.isfinite(costs)
    unreached = np.flatnonzero(~finite[0, 1:k + 1])
    if unreached.size:
        return (f"mandatory node {ids[required[unreached[0]]]!r} cannot be reached from "
                f"start {ids[s]!r}")
    stuck = np.flatnonzero(~finite[1:k + 1, k + 1])
    if stuck.size:
        return (f"destination {ids[d]!r} cannot be reached from mandatory node "
                f"{ids[required[stuck[0]]]!r}")
    if not finite[0, k + 1]:
        return f"destination {ids[d]!r} cannot be reached from start {ids[s]!r}"
    if k > 1:
        block = finite[1:k + 1, 1:k + 1]
        unordered = ~(block | block.T)
        if unordered.any():
            a, b = np.argwhere(unordered)[0]
            return (f"mandatory nodes {ids[required[a]]!r} and {ids[required[b]]!r} cannot "
                    "both be visited: neither can be reached from the other")
    return None


def _check_same_graph(mission: Mission, sp: PathTable) -> None:
    if sp.fingerprint != mission.routing_graph.fingerprint():
        raise ValueError("these shortest paths were computed for another graph")
