"""The itinerary GCN model component (thesis §3.2, §3.3.2, §4.2): build, save, load, use.

Two architectures, both :class:`~maneuver.plugins.learning.gcn.GcnNetwork`:

- ``"gcn-itinerary"`` (:data:`PER_GRAPH`): the thesis' model, trained for one graph:
  the Eq. 3.8 encoding (3 features), the binary adjacency, the flatten readout
  (``n_nodes = graph.n``).  Its checkpoint records the graph's fingerprint and is
  refused on another graph (:func:`check_graph`);
- ``"gcn-itinerary-agnostic"`` (:data:`AGNOSTIC`): one model for any graph (§7.2
  future work 2): the encoding of
  :func:`~maneuver.problems.itinerary.learning.encoding.agnostic_features` (5
  features), the weighted propagation ``exp(-w / mean w)``, the per-node readout.
  No fingerprint.

Heads: ``"node"`` (logits over nodes: the next mandatory node of §3.3.2, or the
first node of the walk of §3.2 — which one a model predicts is what it was trained
on) and ``"value"`` (the optimal cost of §4.2; the agnostic model predicts it in
units of the encoding's per-example scale, :func:`predict_values` converts back).

Inference (:class:`GuidedOrder`, :func:`first_node_preferences`,
:func:`predict_values`) runs under ``torch.no_grad()`` with the module in eval mode.
Per graph and device the propagation matrix is built once and cached (weakly keyed
by the graph).
"""

from __future__ import annotations

import os
import weakref
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from maneuver.errors import ModelError
from maneuver.plugins.learning.checkpoints import CheckpointMetadata, save_checkpoint
from maneuver.plugins.learning.gcn import GcnNetwork, normalized_adjacency
from maneuver.plugins.learning.models import LoadedModel, model_factory, model_spec
from maneuver.problems.itinerary.learning import encoding
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.specs import ModelSpec

PROBLEM = "itinerary"
PER_GRAPH = "gcn-itinerary"
AGNOSTIC = "gcn-itinerary-agnostic"
ARCHITECTURES = (PER_GRAPH, AGNOSTIC)


# -- building --------------------------------------------------------------------------

def build_itinerary_gcn(*, readout: str, head: str = "node", width: int = 100, depth: int = 3,
                        dropout: float = 0.1, batch_norm: bool = True,
                        n_nodes: int | None = None, in_features: int = 3) -> GcnNetwork:
    """The untrained network of a checkpoint's hyperparameters (plain data only).

    ``readout="flatten"`` with ``n_nodes`` and ``in_features=3`` is the per-graph
    model; ``readout="per_node"`` with ``in_features=5`` the agnostic one.
    """
    return GcnNetwork(in_features=in_features, width=width, depth=depth, dropout=dropout,
                      batch_norm=batch_norm, readout=readout, head=head, n_nodes=n_nodes)


def default_hyperparameters(architecture: str, graph: Graph | None = None, *,
                            head: str = "node", **overrides: Any) -> dict[str, Any]:
    """The hyperparameters of a new ``architecture`` network (thesis defaults: width
    100, depth 3, dropout 0.1, batch norm); ``graph`` is needed for the per-graph one."""
    if architecture == PER_GRAPH:
        if graph is None:
            raise ValueError(f"{PER_GRAPH!r} needs the graph it is trained for")
        values: dict[str, Any] = {"readout": "flatten", "n_nodes": graph.n,
                                  "in_features": len(encoding.THESIS_FEATURES)}
    elif architecture == AGNOSTIC:
        values = {"readout": "per_node", "n_nodes": None,
                  "in_features": len(encoding.AGNOSTIC_FEATURES)}
    else:
        raise ValueError(f"unknown architecture {architecture!r}; expected one of "
                         f"{ARCHITECTURES}")
    values.update({"head": head, "width": 100, "depth": 3, "dropout": 0.1,
                   "batch_norm": True})
    values.update(overrides)
    return values


def architecture_of(module: GcnNetwork) -> str:
    """Which architecture a network is, from its readout."""
    return PER_GRAPH if module.readout == "flatten" else AGNOSTIC


def save_itinerary_checkpoint(path: str | os.PathLike[str], module: torch.nn.Module,
                              hyperparameters: dict[str, Any], architecture: str,
                              graph_fingerprint: str | None,
                              training_summary: dict[str, Any]) -> Path:
    """Write a checkpoint (atomically: :func:`~maneuver.plugins.learning.checkpoints.
    save_checkpoint`).  A per-graph model must name its graph's fingerprint, an
    agnostic one must not (it would then be refused on every other graph)."""
    if architecture not in ARCHITECTURES:
        raise ValueError(f"unknown architecture {architecture!r}; expected one of "
                         f"{ARCHITECTURES}")
    if architecture == PER_GRAPH and not graph_fingerprint:
        raise ValueError(f"a {PER_GRAPH!r} checkpoint needs the fingerprint of its graph")
    if architecture == AGNOSTIC and graph_fingerprint is not None:
        raise ValueError(f"a {AGNOSTIC!r} checkpoint serves any graph: graph_fingerprint "
                         "must be None")
    metadata = CheckpointMetadata(architecture=architecture, problem=PROBLEM,
                                  hyperparameters=dict(hyperparameters),
                                  graph_fingerprint=graph_fingerprint,
                                  training=dict(training_summary))
    return save_checkpoint(path, module, metadata)


#: ``ModelSpec.factory`` of each architecture (the plugin names them lazily).
load_per_graph_model = model_factory(PER_GRAPH, PROBLEM, build_itinerary_gcn)
load_agnostic_model = model_factory(AGNOSTIC, PROBLEM, build_itinerary_gcn)


def model_specs() -> list[ModelSpec]:
    """The model components of the itinerary problem (registered by its plugin)."""
    return [
        model_spec("gcn_itinerary", architecture=PER_GRAPH, problem=PROBLEM,
                   build_module=build_itinerary_gcn,
                   summary="GCN trained for one graph (thesis §3.2-3.3, §4.2)"),
        model_spec("gcn_itinerary_agnostic", architecture=AGNOSTIC, problem=PROBLEM,
                   build_module=build_itinerary_gcn,
                   summary="graph-agnostic GCN: one model for any graph (§7.2)"),
    ]


# -- graph inputs ----------------------------------------------------------------------

_ADJACENCY: weakref.WeakKeyDictionary[Graph, dict[tuple[str, str], torch.Tensor]] = \
    weakref.WeakKeyDictionary()


def graph_adjacency(graph: Graph, architecture: str,
                    device: torch.device | str = "cpu") -> torch.Tensor:
    """The propagation matrix of ``architecture`` on ``graph`` (cached per device).

    Per-graph: binary ``A`` (thesis §3.2.2); agnostic: weighted by
    :func:`~maneuver.problems.itinerary.learning.encoding.propagation_weights`.  Arcs
    of a directed graph are used both ways (information flows along and against
    them; costs enter through the features).
    """
    key = (architecture, str(device))
    cached = _ADJACENCY.setdefault(graph, {})
    if key not in cached:
        weights = (None if architecture == PER_GRAPH
                   else encoding.propagation_weights(graph.arc_weights))
        cached[key] = normalized_adjacency(graph.n, graph.arc_tails, graph.arc_heads, weights,
                                           symmetrize=True).to(device)
    return cached[key]


def check_graph(model: LoadedModel, graph: Graph) -> None:
    """Refuse a per-graph checkpoint on another graph (no-op for an agnostic one)."""
    fingerprint = graph.fingerprint()
    try:
        model.check_instance(fingerprint)
    except ModelError:
        bound = str(model.metadata.graph_fingerprint)
        raise ModelError(
            f"the model was trained for another graph (checkpoint graph {bound[:16]}..., "
            f"instance graph {fingerprint[:16]}...); use a graph-agnostic model "
            f"({AGNOSTIC!r}) or train one on this graph with 'maneuver train itinerary'",
            source=model.location, field="metadata.graph_fingerprint") from None
    module = model.module
    n_nodes = getattr(module, "n_nodes", None)
    if n_nodes is not None and n_nodes != graph.n:
        raise ModelError(f"the network has {n_nodes} output nodes, the graph has {graph.n}",
                         source=model.location, field="metadata.hyperparameters.n_nodes")


def _features(architecture: str, graph: Graph, current: np.ndarray, dest: np.ndarray,
              mandatory: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """``(features (N, n, F), agnostic scale (N,) or None)`` of N sub-instances."""
    if architecture == PER_GRAPH:
        return encoding.thesis_features_batch(current, dest, mandatory), None
    rows_from = encoding.distance_rows(graph, current)
    rows_to = encoding.distance_rows(graph, dest, to_targets=True)
    features = encoding.agnostic_features_batch(current, dest, mandatory, rows_from, rows_to)
    return features, encoding.agnostic_scale_batch(rows_from, rows_to)


class _Inference:
    """Shared plumbing: module in eval mode, the graph's matrix, forward passes."""

    def __init__(self, model: LoadedModel) -> None:
        if model.architecture not in ARCHITECTURES:
            raise ModelError(f"not an itinerary GCN: architecture {model.architecture!r}",
                             source=model.location, field="metadata.architecture")
        self.model = model
        self.architecture = model.architecture

    def forward(self, graph: Graph, current: np.ndarray, dest: np.ndarray,
                mandatory: np.ndarray) -> tuple[torch.Tensor, np.ndarray | None]:
        """Raw outputs ``(N, n)`` logits or ``(N,)`` values, and the agnostic scale."""
        features, scale = _features(self.architecture, graph, current, dest, mandatory)
        module = self.model.module
        module.eval()
        device = self.model.device
        with torch.no_grad():
            inputs = torch.from_numpy(features).to(device)
            out = module(inputs, graph_adjacency(graph, self.architecture, device))
        return out, scale


def _mission_arrays(mission: Mission) -> tuple[int, int, np.ndarray]:
    mask = np.zeros(mission.graph.n, dtype=bool)
    mask[mission.required_indices] = True
    return mission.start_index, mission.dest_index, mask


class GuidedOrder(_Inference):
    """The recursive order of §3.3.2.2: from ``current = start``, predict the next
    mandatory node among the REMAINING ones only (the others masked out), move
    there, repeat; one forward pass per step (the last node needs none).

    :meth:`order` serves one mission (batch size 1); :meth:`orders` many missions of
    one graph, all advanced together (one batched pass per step).
    """

    def order(self, mission: Mission) -> np.ndarray:
        """Required mandatory node indices of ``mission`` in the predicted visit order."""
        start, dest, mask = _mission_arrays(mission)
        return self.orders(mission.routing_graph, [start], [dest], [np.flatnonzero(mask)],
                           trained_on=mission.graph)[0]

    def orders(self, graph: Graph, starts: Sequence[int], dests: Sequence[int],
               mandatory: Sequence[Sequence[int] | np.ndarray], *,
               trained_on: Graph | None = None) -> list[np.ndarray]:
        """The order of each mission ``(starts[i], dests[i], mandatory[i])`` on ``graph``.

        Mandatory nodes equal to the start or the destination are dropped (visited
        anyway), as :attr:`Mission.required_indices` does.  ``trained_on``: the graph a
        per-graph model must have been trained for when ``graph`` is a mission's routing
        graph (the given graph without its excluded nodes' and edges' arcs).
        """
        check_graph(self.model, trained_on or graph)

        def step(current: np.ndarray, dest: np.ndarray, remaining: np.ndarray) -> torch.Tensor:
            logits, _ = self.forward(graph, current, dest, remaining)
            allowed = torch.from_numpy(remaining).to(logits.device)
            return logits.masked_fill(~allowed, float("-inf"))

        return recursive_orders(graph.n, starts, dests, mandatory, step)


def recursive_orders(n: int, starts: Sequence[int], dests: Sequence[int],
                     mandatory: Sequence[Sequence[int] | np.ndarray],
                     step: Any) -> list[np.ndarray]:
    """The recursion of §3.3.2.2 for several missions of one ``n``-node graph, advanced
    together: ``step(current, dest, remaining)`` gives the logits ``(B, n)`` of the
    missions still choosing (``-inf`` outside ``remaining``); the argmax is visited
    next.  A mission with one node left takes it without a step.  Mandatory nodes
    equal to the start or the destination are dropped (visited anyway)."""
    count = len(starts)
    if len(dests) != count or len(mandatory) != count:
        raise ValueError("starts, dests and mandatory must have the same length")
    current = np.asarray(starts, dtype=np.int64).copy()
    dest = np.asarray(dests, dtype=np.int64)
    remaining = np.zeros((count, n), dtype=bool)
    for i, nodes in enumerate(mandatory):
        remaining[i, np.asarray(nodes, dtype=np.int64)] = True
    remaining[np.arange(count), current] = False
    remaining[np.arange(count), dest] = False
    result: list[list[int]] = [[] for _ in range(count)]
    while True:
        left = remaining.sum(axis=1)
        for i in np.flatnonzero(left == 1):  # the only choice: no forward pass
            node = int(np.flatnonzero(remaining[i])[0])
            result[i].append(node)
            remaining[i, node] = False
        active = np.flatnonzero(left > 1)
        if not active.size:
            break
        logits = step(current[active], dest[active], remaining[active])
        chosen = logits.argmax(dim=1).cpu().numpy()
        for i, node in zip(active, chosen, strict=True):
            result[i].append(int(node))
            remaining[i, node] = False
            current[i] = node
    return [np.array(nodes, dtype=np.int64) for nodes in result]


def first_node_preferences(model: LoadedModel, mission: Mission) -> np.ndarray:
    """The §3.2 head: the probability (``(n,)`` float64, summing to 1) of each
    out-neighbour of ``start`` being the first node of an optimal walk; 0 elsewhere.

    The softmax (Eq. 3.9) is taken over the neighbours only.  A mission with
    ``start == dest`` and nothing to visit has no first step: all zeros.
    """
    inference = _Inference(model)
    graph = mission.routing_graph  # the exclusions: no arcs at excluded nodes
    check_graph(model, mission.graph)
    start, dest, mask = _mission_arrays(mission)
    neighbours = np.array(graph.neighbours(start), dtype=np.int64)  # writable
    out = np.zeros(graph.n, dtype=np.float64)
    if not neighbours.size or (start == dest and not mask.any()):
        return out
    logits, _ = inference.forward(graph, np.array([start]), np.array([dest]), mask[None])
    chosen = logits[0, torch.from_numpy(neighbours).to(logits.device)].double()
    out[neighbours] = torch.softmax(chosen, dim=0).cpu().numpy()
    return out


def predict_values(model: LoadedModel, graph: Graph, current: Sequence[int] | np.ndarray,
                   dest: Sequence[int] | np.ndarray, mandatory: np.ndarray, *,
                   trained_on: Graph | None = None) -> np.ndarray:
    """The §4.2 value head: the predicted optimal cost of each (sub)instance
    ``(current[i], dest[i], mandatory[i])`` (``mandatory``: bool ``(N, n)``), float64.

    The agnostic model's raw output is in units of the encoding's per-example scale
    and is multiplied back.  ``trained_on``: as in :meth:`GuidedOrder.orders`.
    """
    if getattr(model.module, "head", "value") != "value":
        raise ModelError("the model has no value head (hyperparameter head = 'node')",
                         source=model.location, field="metadata.hyperparameters.head")
    inference = _Inference(model)
    check_graph(model, trained_on or graph)
    values, scale = inference.forward(graph, np.asarray(current), np.asarray(dest),
                                      np.asarray(mandatory))
    result = values.double().cpu().numpy()
    return result * scale if scale is not None else result
