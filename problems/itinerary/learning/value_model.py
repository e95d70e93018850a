"""The torch value model of value iteration (thesis §4.2.1): a GCN with a value head.

Implements the :class:`~maneuver.problems.itinerary.learning.value_iteration.ValueModel`
protocol: :meth:`GcnValueModel.predict` runs the network in eval mode (no gradients)
and :meth:`GcnValueModel.train_step` takes one Adam step of the mean squared loss
(Eq. 4.1) on a batch of the replay window.  Costs are divided by a normaliser before
they reach the network (per graph: the largest finite shortest-path cost of the
graph, so targets lie in about ``[0, |M| + 1]``; agnostic: the per-example scale of
the agnostic encoding), and predictions are multiplied back: value iteration sees
costs in the graph's own unit.  :meth:`GcnValueModel.save` writes a checkpoint whose
network predicts costs directly, as :func:`~.networks.predict_values` reads it.

Imports torch: only the training command imports this module.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import torch

from maneuver.plugins.learning.devices import resolve_device
from maneuver.problems.itinerary.learning.networks import (
    PER_GRAPH,
    build_itinerary_gcn,
    default_hyperparameters,
    save_itinerary_checkpoint,
)
from maneuver.problems.itinerary.learning.training import encode_states, fold_value_scale
from maneuver.problems.itinerary.learning.value_iteration import StateBatch
from maneuver.problems.itinerary.model import Graph
from maneuver.problems.itinerary.paths.shortest_paths import shortest_paths

__all__ = ["GcnValueModel"]


class GcnValueModel:
    """A value-head GCN of ``architecture`` on ``graph`` with its Adam optimiser.

    ``hyperparameters`` override the defaults of
    :func:`~.networks.default_hyperparameters` (the head is always ``"value"``).
    """

    def __init__(self, graph: Graph, *, architecture: str = PER_GRAPH,
                 hyperparameters: dict[str, Any] | None = None, lr: float = 1e-4,
                 device: str = "cpu", seed: int = 0) -> None:
        self.graph = graph
        self.architecture = architecture
        overrides = {k: v for k, v in (hyperparameters or {}).items() if k != "head"}
        self.hyperparameters = default_hyperparameters(architecture, graph, head="value",
                                                       **overrides)
        self.device = resolve_device(device)
        torch.manual_seed(seed)
        self.module = build_itinerary_gcn(**self.hyperparameters).to(self.device)
        self.optimizer = torch.optim.Adam(self.module.parameters(), lr=lr)
        self.steps = 0
        self.scale: float | None = None
        if architecture == PER_GRAPH:
            dist = shortest_paths(graph).dist
            finite = dist[np.isfinite(dist)]
            largest = float(finite.max()) if finite.size else 0.0
            self.scale = largest if largest > 0 else 1.0

    def _encode(self, states: StateBatch) -> tuple[Any, np.ndarray]:
        count = int(np.asarray(states.current).size)
        owner = np.zeros(count, np.int64)
        batch = encode_states(self.architecture, [self.graph], owner,
                              np.asarray(states.current, np.int64),
                              np.asarray(states.dest, np.int64),
                              list(np.asarray(states.mandatory, bool)), self.device)
        unit = batch.scale if batch.scale is not None else np.full(count, self.scale)
        return batch, unit

    def _forward(self, batch: Any) -> torch.Tensor:
        return self.module(batch.features, batch.adjacency)

    def predict(self, states: StateBatch) -> np.ndarray:
        """``f(s)`` of each state, in the graph's cost unit (float64, ``B``)."""
        if not np.asarray(states.current).size:
            return np.empty(0, np.float64)
        batch, unit = self._encode(states)
        self.module.eval()
        with torch.no_grad():
            out = self._forward(batch)
        return out.double().cpu().numpy() * unit

    def train_step(self, states: StateBatch, targets: np.ndarray) -> float:
        """One Adam step on the mean squared error to ``targets / normaliser``; returns
        that (normalised) loss."""
        batch, unit = self._encode(states)
        self.module.train()
        out = self._forward(batch)
        goal = torch.from_numpy(np.asarray(targets, np.float64) / unit).to(
            device=self.device, dtype=out.dtype)
        loss = torch.mean((out - goal) ** 2)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        self.steps += 1
        return float(loss.detach())

    def save(self, path: str | os.PathLike[str], training: dict[str, Any]) -> Path:
        """Write the network as an itinerary checkpoint (per graph: the normaliser folded
        into the output layer, so it predicts costs)."""
        state = (fold_value_scale(self.module, self.scale) if self.scale is not None
                 else self.module.state_dict())
        fingerprint = self.graph.fingerprint() if self.architecture == PER_GRAPH else None
        return save_itinerary_checkpoint(path, state, self.hyperparameters, self.architecture,
                                         fingerprint, {**training, "value_scale": self.scale})
