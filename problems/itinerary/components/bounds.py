"""Bound components of the itinerary stacks: ``[bound] name = "zeta"`` or ``"mst"``.

A bound component is prepared once per mission (``prepare(prepared_mission)``) and
answers per node of the mandatory search tree (``remaining(node)``); the interfaces
are :class:`maneuver.protocols.Bound` and :class:`maneuver.protocols.NodeBound`.
``prepare`` is where per-mission work belongs (a learned bound would load its
encoder output here once); the per-node call must be cheap, it runs for every node.

A node is ``(last, visited, cost, parent)`` (thesis §3.3.4; see
:mod:`maneuver.problems.itinerary.solvers.branch_and_bound`).  The bound is a lower
bound on the cost from ``last`` through every unvisited mandatory terminal to the
destination; the conformance kit checks it against brute force.
"""

from __future__ import annotations

from maneuver.problems.itinerary.paths.prepared import PreparedMission
from maneuver.problems.itinerary.solvers.node_bounds import (
    MinimumSpanningTreeNodeBound,
    ZetaNodeBound,
)
from maneuver.specs import NoOptions

__all__ = ["MinimumSpanningTreeBound", "ZetaBound"]


class ZetaBound:
    """Eq. 3.11 (thesis §3.3.4): half the sum of the cheapest links of each remaining
    terminal, generalized to directed costs."""

    name = "zeta"

    def __init__(self, options: NoOptions | None = None) -> None:
        self.options = options

    def prepare(self, prepared: PreparedMission) -> ZetaNodeBound:
        """Per-node bound over ``prepared.costs`` (one cached vector per remaining set)."""
        return ZetaNodeBound(prepared.costs)


class MinimumSpanningTreeBound:
    """The A* baseline's bound (thesis §3.3.5): MST of the remaining terminals plus
    the cheapest links in and out."""

    name = "mst"

    def __init__(self, options: NoOptions | None = None) -> None:
        self.options = options

    def prepare(self, prepared: PreparedMission) -> MinimumSpanningTreeNodeBound:
        """Per-node bound over ``prepared.costs`` (one cached vector per visited set)."""
        return MinimumSpanningTreeNodeBound(prepared.costs)
