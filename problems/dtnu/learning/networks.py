"""The ``"mpnn-dtnu"`` model: build, save, load, infer (thesis §6.2.4, §6.2.4.1).

The network is :class:`~maneuver.plugins.learning.mpnn.MpnnNetwork` on the graphs of
:mod:`.graph_encoding` (``node_in`` / ``edge_in`` fixed by the encoding's feature
lists, recorded in the checkpoint so that a checkpoint of another encoding width is
refused).  Thesis defaults: 5 layers, 32 node features, edge MLPs of 128 hidden
units, residual connections, batch normalization, dropout 0.1 (keep rate 0.9);
train with Adagrad, learning rate ``1e-4``
(:func:`maneuver.plugins.learning.mpnn.default_optimizer`).

Inference (:func:`probabilities`) runs batched, under ``torch.no_grad()``, with the
module in eval mode, and returns for each graph the probability of each *active*
node (the unscheduled controllables, then WAIT: ``graph.active_names``) that the
child it stands for is R-TDC.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from maneuver.errors import ModelError
from maneuver.plugins.learning.checkpoints import CheckpointMetadata, save_checkpoint
from maneuver.plugins.learning.models import LoadedModel, ModelOptions, model_factory
from maneuver.plugins.learning.mpnn import GraphBatch, MpnnNetwork, collate_graphs
from maneuver.plugins.learning.torch_state import torch_threads
from maneuver.problems.dtnu.learning.graph_encoding import (
    EDGE_FEATURE_COUNT,
    NODE_FEATURE_COUNT,
    GraphArrays,
)
from maneuver.problems.dtnu.learning.specs import ARCHITECTURE, PROBLEM, model_specs

__all__ = ["ARCHITECTURE", "PROBLEM", "build_dtnu_mpnn", "collate", "default_hyperparameters",
           "load_dtnu_model", "model_specs", "probabilities", "save_dtnu_checkpoint"]

#: Graphs per forward pass of :func:`probabilities`.
INFERENCE_BATCH = 256


class _WidthMismatch(ValueError):
    """Hyperparameters for another encoding (reported by :func:`load_dtnu_model` as a
    :class:`ModelError` naming the checkpoint)."""


def build_dtnu_mpnn(*, node_in: int = NODE_FEATURE_COUNT, edge_in: int = EDGE_FEATURE_COUNT,
                    width: int = 32, layers: int = 5, edge_hidden: int = 128,
                    residual: bool = True, batch_norm: bool = True,
                    dropout: float = 0.1) -> MpnnNetwork:
    """The untrained network of a checkpoint's hyperparameters (plain data only)."""
    if node_in != NODE_FEATURE_COUNT or edge_in != EDGE_FEATURE_COUNT:
        raise _WidthMismatch(f"the network reads {node_in} node and {edge_in} edge features; "
                             f"this graph encoding has {NODE_FEATURE_COUNT} and "
                             f"{EDGE_FEATURE_COUNT}")
    return MpnnNetwork(node_in, edge_in, width=width, layers=layers, edge_hidden=edge_hidden,
                       residual=residual, batch_norm=batch_norm, dropout=dropout)


def default_hyperparameters(**overrides: Any) -> dict[str, Any]:
    """The thesis' architecture (§6.2.4.1), with ``overrides`` (``layers=3``...)."""
    values: dict[str, Any] = {"node_in": NODE_FEATURE_COUNT, "edge_in": EDGE_FEATURE_COUNT,
                              "width": 32, "layers": 5, "edge_hidden": 128, "residual": True,
                              "batch_norm": True, "dropout": 0.1}
    unknown = sorted(set(overrides) - set(values))
    if unknown:
        raise ValueError(f"unknown hyperparameters {unknown}; expected some of "
                         f"{sorted(values)}")
    values.update(overrides)
    return values


def save_dtnu_checkpoint(path: str | os.PathLike[str], module: torch.nn.Module,
                         hyperparameters: dict[str, Any],
                         training_summary: dict[str, Any]) -> Path:
    """Write an ``"mpnn-dtnu"`` checkpoint atomically (no graph fingerprint: the model
    serves any DTNU)."""
    metadata = CheckpointMetadata(architecture=ARCHITECTURE, problem=PROBLEM,
                                  hyperparameters=dict(hyperparameters),
                                  graph_fingerprint=None, training=dict(training_summary))
    return save_checkpoint(path, module, metadata)


_load = model_factory(ARCHITECTURE, PROBLEM, build_dtnu_mpnn)


def load_dtnu_model(options: ModelOptions) -> LoadedModel:
    """``ModelSpec.factory`` of ``mpnn_dtnu`` (named lazily by :mod:`.specs`): the
    checkpoint must be ``"mpnn-dtnu"`` for ``"dtnu"``, with this encoding's widths."""
    try:
        return _load(options)
    except _WidthMismatch as exc:
        raise ModelError(str(exc), source=options.checkpoint,
                         field="metadata.hyperparameters") from None


def collate(graphs: Sequence[GraphArrays], device: torch.device | str = "cpu",
            ) -> tuple[GraphBatch, torch.Tensor]:
    """One batch of ``graphs`` and its active-node mask ``(N,)`` (for training: the
    loss is taken on active nodes only)."""
    batch = collate_graphs([(g.node_features, g.edge_index, g.edge_features) for g in graphs],
                           device)
    active = torch.from_numpy(np.concatenate([g.active for g in graphs])).to(device)
    return batch, active


def _module_of(model: LoadedModel | torch.nn.Module) -> tuple[torch.nn.Module, torch.device]:
    if isinstance(model, LoadedModel):
        if model.architecture != ARCHITECTURE:
            raise ModelError(f"not a DTNU MPNN: architecture {model.architecture!r}",
                             source=model.location, field="metadata.architecture")
        return model.module, model.device
    parameter = next(model.parameters(), None)
    return model, parameter.device if parameter is not None else torch.device("cpu")


def probabilities(model: LoadedModel | torch.nn.Module, graphs: Sequence[GraphArrays], *,
                  threads: int | None = None,
                  batch_size: int = INFERENCE_BATCH) -> list[np.ndarray]:
    """For each graph, the probabilities ``(active count,)`` float64 of its active
    nodes, in the order of ``graph.active_names``.

    ``model``: the stack's :class:`LoadedModel` (or a bare module, e.g. during
    training); the module is put in eval mode.  Batched by ``batch_size`` graphs.
    """
    module, device = _module_of(model)
    module.eval()
    result: list[np.ndarray] = []
    with torch_threads(threads), torch.no_grad():
        for start in range(0, len(graphs), batch_size):
            chunk = graphs[start:start + batch_size]
            batch, active = collate(chunk, device)
            logits = module(batch.node_features, batch.edge_index, batch.edge_features)
            values = torch.sigmoid(logits).double().cpu().numpy()
            mask = active.cpu().numpy()
            offset = 0
            for size in batch.sizes:
                part = slice(offset, offset + size)
                result.append(values[part][mask[part]])
                offset += size
    return result
