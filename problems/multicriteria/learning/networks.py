"""The feasibility networks (thesis §5.2.2): the 4-layer MLP and the logistic-regression
baseline, their checkpoints and their model component.

Both take the raw feature vector ``x = [rain, fog, wind, max_slope, distance]``
(:data:`~.dataset.FEATURES`) and return the probability that the edge is crossed
autonomously.  The normalisation (the training set's mean and standard deviation per
feature) is part of the network, as buffers rebuilt from the checkpoint's
hyperparameters, so a checkpoint says in its metadata which features it reads, in which
order, and how it scales them, and a caller never normalises by hand.

- ``"mlp-feasibility"``: 4 fully connected layers (``hidden`` widths, default 64, 64,
  32, then 1), each hidden one followed by batch normalisation (momentum 0.1: the
  thesis' moving-average decay 0.9), ReLU and dropout 0.1, a sigmoid output (§5.2.2,
  "Implementation Details");
- ``"logreg-feasibility"``: one linear layer and a sigmoid on the same normalised
  features (the 71% baseline of §5.2.2).

Checkpoints follow the learning plugins' rules
(:mod:`maneuver.plugins.learning.checkpoints`: plain metadata, weights read with
``torch.load(weights_only=True)``); the model spec ``feasibility_mlp`` loads one for a
stack's ``[model]`` table.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from maneuver.plugins.learning.checkpoints import (
    CheckpointMetadata,
    load_checkpoint,
    save_checkpoint,
)
from maneuver.plugins.learning.models import build_network, model_factory
from maneuver.problems.multicriteria.learning.dataset import FEATURES

PROBLEM = "multicriteria"
MLP = "mlp-feasibility"
LOGREG = "logreg-feasibility"
ARCHITECTURES = (MLP, LOGREG)
DEFAULT_HIDDEN = (64, 64, 32)
DEFAULT_DROPOUT = 0.1
BATCH_NORM_MOMENTUM = 0.1


class _Normalise(torch.nn.Module):
    """``(x - mean) / std`` with the training set's statistics kept as buffers."""

    def __init__(self, mean: Sequence[float], std: Sequence[float]) -> None:
        super().__init__()
        self.register_buffer("mean", torch.tensor(list(mean), dtype=torch.float32))
        self.register_buffer("std", torch.tensor([s if s > 0 else 1.0 for s in std],
                                                 dtype=torch.float32))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean) / self.std


class FeasibilityNetwork(torch.nn.Module):
    """Normalisation, then ``body``, then a sigmoid: ``forward(x)`` is a probability,
    ``logits(x)`` what the loss reads (``binary_cross_entropy_with_logits`` is the
    numerically safe form of Eq. 5.1)."""

    def __init__(self, features: Sequence[str], mean: Sequence[float], std: Sequence[float],
                 body: torch.nn.Module) -> None:
        super().__init__()
        if tuple(features) != FEATURES:
            # the edge features are computed in this order (``criteria.edge_features``)
            raise ValueError(f"features must be {list(FEATURES)}, got {list(features)}")
        if not (len(features) == len(mean) == len(std)):
            raise ValueError("features, mean and std must have the same length")
        self.features = tuple(features)
        self.normalise = _Normalise(mean, std)
        self.body = body

    def logits(self, x: torch.Tensor) -> torch.Tensor:
        """The pre-sigmoid output, one per row."""
        return self.body(self.normalise(x)).squeeze(-1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self.logits(x))


def build_feasibility_mlp(*, features: Sequence[str], mean: Sequence[float],
                          std: Sequence[float], hidden: Sequence[int] = DEFAULT_HIDDEN,
                          dropout: float = DEFAULT_DROPOUT) -> FeasibilityNetwork:
    """The untrained MLP of a checkpoint's hyperparameters (plain data only)."""
    layers: list[torch.nn.Module] = []
    width = len(features)
    for size in hidden:
        layers += [torch.nn.Linear(width, int(size)),
                   torch.nn.BatchNorm1d(int(size), momentum=BATCH_NORM_MOMENTUM),
                   torch.nn.ReLU(), torch.nn.Dropout(float(dropout))]
        width = int(size)
    layers.append(torch.nn.Linear(width, 1))
    return FeasibilityNetwork(features, mean, std, torch.nn.Sequential(*layers))


def build_feasibility_logreg(*, features: Sequence[str], mean: Sequence[float],
                             std: Sequence[float]) -> FeasibilityNetwork:
    """The untrained logistic regression on the same normalised features."""
    return FeasibilityNetwork(features, mean, std, torch.nn.Linear(len(features), 1))


BUILDERS = {MLP: build_feasibility_mlp, LOGREG: build_feasibility_logreg}

#: ``ModelSpec.factory`` of ``feasibility_mlp``: ``factory(ModelOptions) -> LoadedModel``.
load_feasibility_mlp = model_factory(MLP, PROBLEM, build_feasibility_mlp)


def save_feasibility_checkpoint(path: str | os.PathLike[str], module: FeasibilityNetwork,
                                architecture: str, hyperparameters: dict[str, Any],
                                training: dict[str, Any]) -> Path:
    """Write ``module`` with its metadata (not bound to a graph: it reads only the five
    features, whatever terrain they come from)."""
    metadata = CheckpointMetadata(architecture=architecture, problem=PROBLEM,
                                  hyperparameters=hyperparameters, graph_fingerprint=None,
                                  training=training)
    return save_checkpoint(path, module, metadata)


def load_feasibility_checkpoint(location: str | os.PathLike[str], architecture: str = MLP,
                                device: str = "cpu") -> FeasibilityNetwork:
    """The network of a checkpoint for ``architecture``, in eval mode (another
    architecture or problem: a ModelError naming the file and the field)."""
    state, metadata = load_checkpoint(location, architecture=architecture, problem=PROBLEM,
                                      device=device)
    module = build_network(BUILDERS[architecture], metadata, str(location), state)
    module.load_state_dict(state)
    return module.to(device).eval()


def predict(module: torch.nn.Module, features: Any) -> Any:
    """Crossing probabilities of rows of raw features (a numpy array ``rows x 5``)."""
    with torch.no_grad():
        x = torch.as_tensor(np.asarray(features, dtype=np.float32))
        return module.eval()(x).cpu().numpy()
