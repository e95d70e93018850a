"""Itinerary components guided by a GCN (thesis §3.3.4, §3.2.4, §4.2): ``[[heuristics]]``
``gcn_order`` and ``gcn_value``.

Both receive the stack's loaded model (``factory(options, model)``: a
:class:`~maneuver.plugins.learning.models.LoadedModel` of architecture
``gcn-itinerary`` or ``gcn-itinerary-agnostic``) and are prepared once per mission:

- :class:`GcnOrder`: the recursive order of §3.3.2.2 (next mandatory node among the
  remaining ones, repeatedly) as an order of terminals; its cost is the initial upper
  bound of B&B (§3.3.4, Figure 3.6), the incumbent/cutoff of the flow model
  (``probing``), and its ranks may order B&B's children (``children = "heuristic"``).
  It is a heuristic like nearest neighbour + 2-opt: a bad model makes the search
  slower, never its answer wrong;
- :class:`GcnValue`: the §4.2 value head as A*'s ``h`` (solver ``astar_guided``):
  the successors of an expanded state are priced in one batched forward pass.  Not
  admissible: the walk is ``feasible``, never ``optimal``.

Inference runs inside the solve (its seconds are in the result's stats) and, by
default, on one torch thread: for networks this small, more threads cost far more
in synchronisation than they gain (measured ~100x slower with 2 threads on a loaded
2-core machine).  torch is imported only when a component is built, so the plugin's
registration and these option classes stay importable without the ``learn`` extra.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from maneuver.budget import Deadline
from maneuver.errors import ModelError
from maneuver.plugins.learning.torch_state import torch_threads
from maneuver.problems.itinerary.paths.prepared import PreparedMission
from maneuver.problems.itinerary.paths.terminals import OrderSolution, order_cost

__all__ = ["GcnOptions", "GcnOrder", "GcnValue"]


@dataclass(frozen=True)
class GcnOptions:
    """``threads``: torch intra-op threads during inference (``0``: leave torch's own
    setting); restored afterwards."""

    threads: int = 1

    def __post_init__(self) -> None:
        if isinstance(self.threads, bool) or not isinstance(self.threads, int) \
                or self.threads < 0:
            raise ValueError(f"threads must be a non-negative integer, got {self.threads!r}")


def _head_of(model: Any) -> str:
    return str(getattr(model.module, "head", "node"))


def _served_mission(prepared: PreparedMission, name: str, model: Any) -> Any:
    """The mission (its graph: a GCN reads the graph, not only the terminal matrix),
    once ``model`` is known to serve that graph (a per-graph model is refused on
    another graph, naming its checkpoint)."""
    from maneuver.problems.itinerary.learning.networks import check_graph

    if prepared.mission is None:
        raise ModelError(f"heuristic {name!r} needs the mission's graph; it was given a "
                         "terminal matrix only", field="heuristics.name", value=name)
    check_graph(model, prepared.mission.graph)
    return prepared.mission


class GcnOrder:
    """``[[heuristics]] name = "gcn_order"``: the GCN's recursive order of the mandatory
    nodes (§3.3.2.2) as an initial incumbent (§3.3.4)."""

    name = "gcn_order"

    def __init__(self, options: GcnOptions | None, model: Any) -> None:
        from maneuver.problems.itinerary.learning.networks import AGNOSTIC, GuidedOrder

        self.options = options or GcnOptions()
        if _head_of(model) != "node":
            raise ModelError(f"heuristic 'gcn_order' needs a model with a node head (next "
                             f"mandatory node); this one has head {_head_of(model)!r}",
                             source=model.location, field="metadata.hyperparameters.head")
        self.model = model
        self.guide = GuidedOrder(model)
        self.fast = None
        if model.architecture == AGNOSTIC:
            from maneuver.problems.itinerary.learning.fast_order import FastGuidedOrder

            self.fast = FastGuidedOrder.from_model(model)

    def step_logits(self, graph: Any, current: int, dest: int,
                    remaining: np.ndarray) -> Any:
        """Logits ``(1, n)`` of one step of the recursion (the fast path for the
        agnostic model: sparse propagation, readout on the remaining nodes; the same
        choices as the model's own forward pass)."""
        if self.fast is not None:
            from maneuver.problems.itinerary.learning.fast_order import graph_inputs

            inputs = graph_inputs(graph, self.fast.device)
            return self.fast.logits(inputs, np.array([current]), np.array([dest]),
                                    remaining[None])
        logits, _ = self.guide.forward(graph, np.array([current]), np.array([dest]),
                                       remaining[None])
        return logits

    def prepare(self, prepared: PreparedMission) -> PreparedGcnOrder:
        """Check that the model serves this graph (:func:`_served_mission`); the
        inference waits for ``propose``."""
        _served_mission(prepared, self.name, self.model)
        return PreparedGcnOrder(self, prepared)


class PreparedGcnOrder:
    """One mission's GCN order: computed once, on the first ``propose``."""

    def __init__(self, owner: GcnOrder, prepared: PreparedMission) -> None:
        self.owner = owner
        self.prepared = prepared
        self.solution: OrderSolution | None = None

    def propose(self, deadline: Deadline) -> OrderSolution | None:
        """The order of terminals ``1..k`` the GCN predicts, with its cost, unproven
        (``None`` when the budget is already spent).

        The recursion of §3.3.2.2 (one forward pass per step, the model's
        :class:`~maneuver.problems.itinerary.learning.networks.GuidedOrder`) polls the
        deadline between steps; should it pass, the order is completed nearest
        neighbour first on the terminal matrix (``stats["inference_complete"]`` False).
        """
        if self.solution is not None:
            return self.solution
        if deadline.expired():
            return None
        prepared = self.prepared
        started = time.perf_counter()
        with torch_threads(self.owner.options.threads):
            order, complete = self._recursive_order(deadline)
        seconds = time.perf_counter() - started
        cost = order_cost(prepared.costs, order)
        self.solution = OrderSolution(order, cost, False, -np.inf,
                                      {"inference_seconds": seconds,
                                       "inference_complete": complete,
                                       "source": "gcn_order"})
        return self.solution

    def _recursive_order(self, deadline: Deadline) -> tuple[tuple[int, ...], bool]:
        """Terminal indices in the GCN's order, and whether the GCN chose them all."""
        import torch

        prepared = self.prepared
        mission = prepared.mission
        graph = mission.routing_graph  # exclusions: no edges at excluded nodes
        terminal_of = {int(node): t for t, node in enumerate(prepared.terminals[1:-1], 1)}
        remaining = np.zeros(graph.n, dtype=bool)
        remaining[list(terminal_of)] = True
        current = mission.start_index
        order: list[int] = []
        while remaining.sum() > 1 and not deadline.expired():
            logits = self.owner.step_logits(graph, current, mission.dest_index, remaining)
            allowed = torch.from_numpy(remaining[None]).to(logits.device)
            current = int(logits.masked_fill(~allowed, float("-inf")).argmax(dim=1)[0])
            remaining[current] = False
            order.append(terminal_of[current])
        complete = remaining.sum() <= 1
        left = {terminal_of[int(node)] for node in np.flatnonzero(remaining)}
        last = order[-1] if order else 0
        while left:  # the single last node, or the rest after the deadline
            last = min(left, key=lambda t: (prepared.costs[last, t], t))
            order.append(last)
            left.discard(last)
        return tuple(order), complete


class GcnValue:
    """``[[heuristics]] name = "gcn_value"``: the §4.2 value head as A*'s ``h``
    (solver ``astar_guided``; refused for a model without a value head)."""

    name = "gcn_value"
    #: A* reads this flag: the component estimates values of planning states.
    estimates_values = True

    def __init__(self, options: GcnOptions | None, model: Any) -> None:
        self.options = options or GcnOptions()
        if _head_of(model) != "value":
            raise ModelError(f"heuristic 'gcn_value' needs a model with a value head "
                             f"(thesis §4.2); this one has head {_head_of(model)!r}: train "
                             "one with the value head", source=model.location,
                             field="metadata.hyperparameters.head")
        self.model = model

    def prepare(self, prepared: PreparedMission) -> PreparedGcnValue:
        """Bind the model to one mission's graph (refused on a graph it does not serve)."""
        return PreparedGcnValue(self, _served_mission(prepared, self.name, self.model))


class PreparedGcnValue:
    """Estimates of the remaining cost of planning states ``(u, R)`` of one mission."""

    def __init__(self, owner: GcnValue, mission: Any) -> None:
        self.owner = owner
        self.mission = mission
        self.mandatory = np.asarray(mission.required_indices, dtype=np.int64)
        self.inference_seconds = 0.0
        self.batches = 0

    def estimate(self, nodes: np.ndarray, remaining: np.ndarray) -> np.ndarray:
        """``h`` of states ``(nodes[i], remaining[i])`` (``remaining`` bool ``(N, k)``
        over the mission's required nodes) in one forward pass."""
        from maneuver.problems.itinerary.learning.networks import predict_values

        graph = self.mission.routing_graph
        count = int(np.asarray(nodes).size)
        mask = np.zeros((count, graph.n), dtype=bool)
        rows, columns = np.nonzero(np.asarray(remaining, dtype=bool))
        mask[rows, self.mandatory[columns]] = True
        started = time.perf_counter()
        with torch_threads(self.owner.options.threads):
            values = predict_values(self.owner.model, graph, np.asarray(nodes, np.int64),
                                    np.full(count, self.mission.dest_index, np.int64), mask,
                                    trained_on=self.mission.graph)
        self.inference_seconds += time.perf_counter() - started
        self.batches += 1
        return values

    def propose(self, deadline: Deadline) -> OrderSolution | None:
        """No order: this component guides A* through :meth:`estimate` only."""
        return None
