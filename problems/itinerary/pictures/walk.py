"""The itinerary of a result, read back against a graph: what the picture and the GeoJSON
both draw (docs/pictures.md).

A result file travels apart from its graph (``maneuver plot RESULT.json GRAPH``), so
the path it names is checked step by step against the graph it is drawn on: a node the
graph lacks, or two consecutive nodes no arc links, means the wrong graph was given, and
the error names the file, the position in ``solution.path`` and the nodes.  The costs
are the graph's own arc weights, found as
:func:`maneuver.problems.itinerary.results.path_cost` finds them (the out-arcs of the
canonical graph), so the cumulative cost of the last vertex is the result's cost.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.result import Result

NodeId = int | str


@dataclass(frozen=True)
class Walk:
    """A result's node path as graph indices, with what both pictures need.

    ``arc_costs[i]`` is the weight of the arc ``path[i] -> path[i + 1]``;
    ``order`` the mandatory node ids in first-visit order; ``legs`` the index ranges
    ``(first, last)`` (inclusive, positions in ``path``) between consecutive terminals:
    start, each mandatory node at its first visit, destination.  A leg of no step (a
    mandatory node that is the start) is left out.
    """

    path: tuple[int, ...]
    arc_costs: tuple[float, ...]
    order: tuple[NodeId, ...]
    legs: tuple[tuple[int, int], ...]

    @property
    def cumulative_costs(self) -> list[float]:
        """Cost from the start to each vertex of the path (``0`` first)."""
        return [0.0, *itertools.accumulate(self.arc_costs)]

    @property
    def cost(self) -> float:
        """The walk's cost from the graph's arc weights."""
        return float(sum(self.arc_costs))


def find_node(graph: Graph, node: Any) -> int | None:
    """The index of ``node``; an id read back from JSON may differ from the graph's in
    type only (``"123"`` against ``123``, OSM ids through GraphML), so both spellings
    are tried."""
    index = graph.index
    if isinstance(node, bool):
        return None
    if node in index:
        return index[node]
    if isinstance(node, int) and str(node) in index:
        return index[str(node)]
    if isinstance(node, str) and node.lstrip("-").isdigit() and int(node) in index:
        return index[int(node)]
    return None


def arc_weight(graph: Graph, tail: int, head: int) -> float | None:
    """Weight of the arc ``tail -> head`` (indices), ``None`` when there is none."""
    lo, hi = graph.out_indptr[tail], graph.out_indptr[tail + 1]
    hits = np.flatnonzero(graph.out_indices[lo:hi] == head)
    return None if hits.size == 0 else float(graph.out_weights[lo + hits[0]])


def path_indices(graph: Graph, path: Sequence[Any], *, source: str | None = None,
                 graph_name: str | None = None) -> tuple[list[int], list[float]]:
    """``path`` (node ids) as indices of ``graph`` and the weight of each step.

    A node ``graph`` lacks, or a step along no arc, is an :class:`InputError` naming
    ``source`` (the result), the position in ``solution.path`` and the node or arc.
    """
    where = f" of {graph_name}" if graph_name else ""
    hint = " (is it the graph the result was solved on?)"
    indices: list[int] = []
    for position, node in enumerate(path):
        index = find_node(graph, node)
        if index is None:
            raise InputError(f"node {node!r} is not a node of the graph{where}{hint}",
                             source=source, field=f"solution.path[{position}]")
        indices.append(index)
    costs: list[float] = []
    for position, (a, b) in enumerate(itertools.pairwise(indices)):
        weight = arc_weight(graph, a, b)
        if weight is None:
            raise InputError(f"no edge {path[position]!r} -> {path[position + 1]!r} in the "
                             f"graph{where}{hint}", source=source,
                             field=f"solution.path[{position}]")
        costs.append(weight)
    return indices, costs


def first_visits(graph: Graph, path: Sequence[int], mandatory: Sequence[int]) -> list[int]:
    """Indices of ``mandatory`` in the order ``path`` first reaches them."""
    wanted = set(mandatory)
    order: list[int] = []
    for node in path:
        if node in wanted:
            order.append(node)
            wanted.discard(node)
    return order


def result_walk(mission: Mission, result: Result, *, source: str | None = None,
                graph_name: str | None = None) -> Walk | None:
    """The walk of ``result`` on ``mission.graph``, ``None`` when the result has no path
    (infeasible, unknown).

    The visiting order is ``solution["order"]`` when the result has one (itinerary
    results, thesis §3.3.4), else the first visits of the mission's mandatory nodes
    (multi-criteria results carry no order).  An order naming a node the path never
    visits is refused: the result and the mission do not belong together.
    """
    solution = result.solution if isinstance(result.solution, dict) else {}
    path = solution.get("path")
    if not isinstance(path, list) or not path:
        return None
    graph = mission.graph
    indices, costs = path_indices(graph, path, source=source, graph_name=graph_name)
    raw_order = solution.get("order")
    if isinstance(raw_order, list):
        on_path = set(indices)
        order_indices = []
        for position, node in enumerate(raw_order):
            index = find_node(graph, node)
            if index is None or index not in on_path:
                raise InputError(f"node {node!r} is not on the result's path",
                                 source=source, field=f"solution.order[{position}]")
            order_indices.append(index)
    else:
        order_indices = first_visits(graph, indices, mission.mandatory_indices.tolist())
    firsts = {node: indices.index(node) for node in order_indices}
    cuts = sorted({0, *firsts.values(), len(indices) - 1})
    legs = tuple((a, b) for a, b in itertools.pairwise(cuts) if b > a)
    ids = graph.node_ids
    return Walk(tuple(indices), tuple(costs), tuple(ids[i] for i in order_indices), legs)


def headline(result: Result, walk: Walk | None) -> str:
    """``status optimal · cost 1234.5`` (and the other objectives of a multi-criteria
    result): the line the picture's title and the GeoJSON both report."""
    parts = [f"status {result.status}"]
    cost = result_cost(result, walk)
    if cost is not None:
        parts.append(f"cost {cost:.6g}")
    for name, value in (result.objectives or {}).items():
        if name not in ("distance", "cost") and isinstance(value, int | float):
            parts.append(f"{name.replace('_', ' ')} {value:.4g}")
    return " · ".join(parts)


def result_cost(result: Result, walk: Walk | None) -> float | None:
    """The result's objective when finite, else the walk's cost, else ``None``."""
    objective = result.objective
    if isinstance(objective, int | float) and np.isfinite(objective):
        return float(objective)
    return walk.cost if walk is not None else None
