"""The training loop of the itinerary GCNs (thesis §3.2.3.3, §3.3.2.1, §3.3.5, §4.2).

:func:`train_model` fits a network of :mod:`.models` to an
:class:`~maneuver.problems.itinerary.learning.examples.ExampleSet` (the per-graph
model) or to several graphs' sets (the graph-agnostic model, whose mini-batches mix
graphs through the block-diagonal adjacency of
:func:`~maneuver.plugins.learning.gcn.block_diagonal`).

Targets (``head``):

- ``"next"`` (default, §3.3.2): the next mandatory node.  Cross-entropy (Eq. 3.10)
  over the logits masked to the REMAINING mandatory nodes, the choice the recursive
  order of §3.3.2.2 makes;
- ``"first"`` (§3.2): the node right after ``current``.  The logits are masked to
  the out-neighbours of ``current`` (the first node of a walk is always one of
  them, and :func:`~.models.first_node_preferences` takes its softmax over them
  too), so the network is not trained to rule out impossible nodes;
- ``"value"`` (§4.2, Eq. 4.1): mean squared error on the optimal cost divided by a
  normaliser, so that targets are about 1 whatever the graph's unit: per graph the
  largest training target (stored in the checkpoint's training summary, and folded
  into the output layer when the checkpoint is written, so the saved network
  predicts costs as :func:`~.models.predict_values` expects); for the agnostic
  model the per-example scale of the agnostic encoding
  (:func:`~.encoding.agnostic_scale_batch`), which ``predict_values`` multiplies back.

Examples with fewer than two allowed choices (one mandatory node left; a current
node with one neighbour) are left out of training and of the accuracy: their loss is
exactly 0 and the recursive order takes them without the network, so counting them
would only inflate the accuracy.  The report says how many were left out.

Accuracy is ``argmax`` over the masked logits equal to the label.  The best network
by validation loss is written atomically with :func:`~.models.save_itinerary_checkpoint`
(early stopping after ``patience`` epochs without a lower validation loss).  Beside
it, ``<checkpoint stem>.resume.pt`` holds the model and optimiser state, the epoch,
the torch RNG state, the history and the best so far, rewritten atomically after
every epoch and read with ``torch.load(weights_only=True)``: an interruption loses at
most the epoch in progress and ``resume=True`` continues exactly (the shuffle of epoch
``e`` is drawn from ``(seed, e)``, so it needs no saved numpy state).  Training curves
(loss and accuracy per epoch, training vs validation, like Figures 3.2-3.3) go to
``<checkpoint stem>.curves.png`` when matplotlib is installed.

This module imports torch: it is only imported by the training command.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import torch

from maneuver.errors import InputError
from maneuver.plugins.learning.checkpoints import training_summary
from maneuver.plugins.learning.devices import resolve_device
from maneuver.plugins.learning.gcn import block_diagonal, masked_log_softmax, pad_by_graph
from maneuver.plugins.learning.resume import (
    curves_path,
    load_resume,
    resume_path,
    save_resume,
)
from maneuver.problems.itinerary.learning import encoding
from maneuver.problems.itinerary.learning.examples import ExampleSet
from maneuver.problems.itinerary.learning.models import (
    AGNOSTIC,
    ARCHITECTURES,
    PER_GRAPH,
    build_itinerary_gcn,
    default_hyperparameters,
    graph_adjacency,
    save_itinerary_checkpoint,
)
from maneuver.problems.itinerary.model import Graph
from maneuver.progress import clock

__all__ = ["HEADS", "RESUME_FORMAT", "EncodedBatch", "TrainingReport", "curves_path",
           "encode_states", "fold_value_scale", "resume_path", "train_model",
           "write_training_curves"]

HEADS = ("next", "first", "value")
RESUME_FORMAT = "maneuver-itinerary-training-resume"
RESUME_VERSION = 1
#: Batch size of the validation passes (no gradients: memory is the only limit).
EVAL_BATCH = 1024
#: A progress line of a pass (training or validation) goes to a log at most this often.
PROGRESS_SECONDS = 10.0

Parts = Sequence[tuple[Graph, ExampleSet]]


# -- encoding a batch ------------------------------------------------------------------

@dataclass
class EncodedBatch:
    """The network inputs of ``B`` examples and what the loss needs.

    ``features`` ``(B, n, F)`` with one shared ``adjacency`` (one graph), or ``(N, F)``
    with the block-diagonal ``adjacency`` and ``graph_index`` (several graphs: one
    block per example).  ``scale`` (``(B,)`` float64) is the per-example value unit of
    the agnostic encoding, ``None`` for the thesis encoding.
    """

    features: torch.Tensor
    adjacency: torch.Tensor
    graph_index: torch.Tensor | None
    count: int
    scale: np.ndarray | None


def encode_states(architecture: str, graphs: Sequence[Graph], owner: np.ndarray,
                  current: np.ndarray, dest: np.ndarray, mandatory: Sequence[np.ndarray],
                  device: torch.device) -> EncodedBatch:
    """Encode ``B`` (sub)instances; ``owner[i]`` indexes ``graphs``, ``mandatory[i]``
    is the bool mask of example ``i`` (its graph's ``n`` entries)."""
    count = int(owner.size)
    distinct = np.unique(owner)
    if distinct.size == 1:
        graph = graphs[int(distinct[0])]
        masks = np.stack(mandatory) if count else np.zeros((0, graph.n), bool)
        if architecture == PER_GRAPH:
            features, scale = encoding.thesis_features_batch(current, dest, masks), None
        else:
            rows_from = encoding.distance_rows(graph, current)
            rows_to = encoding.distance_rows(graph, dest, to_targets=True)
            features = encoding.agnostic_features_batch(current, dest, masks, rows_from,
                                                        rows_to)
            scale = encoding.agnostic_scale_batch(rows_from, rows_to)
        return EncodedBatch(torch.from_numpy(features).to(device),
                            graph_adjacency(graph, architecture, device), None, count, scale)
    if architecture == PER_GRAPH:
        raise ValueError(f"a {PER_GRAPH!r} batch must come from one graph")
    blocks, matrices, scales = [], [], np.empty(count)
    for g in distinct.tolist():
        rows = np.flatnonzero(owner == g)
        graph = graphs[g]
        rows_from = encoding.distance_rows(graph, current[rows])
        rows_to = encoding.distance_rows(graph, dest[rows], to_targets=True)
        masks = np.stack([mandatory[i] for i in rows])
        feats = encoding.agnostic_features_batch(current[rows], dest[rows], masks,
                                                 rows_from, rows_to)
        scales[rows] = encoding.agnostic_scale_batch(rows_from, rows_to)
        for position, i in enumerate(rows.tolist()):
            blocks.append((i, feats[position]))
    blocks.sort(key=lambda item: item[0])
    for i in range(count):
        matrices.append(graph_adjacency(graphs[int(owner[i])], architecture, device))
    adjacency, graph_index = block_diagonal(matrices)
    features = torch.from_numpy(np.concatenate([f for _, f in blocks])).to(device)
    return EncodedBatch(features, adjacency, graph_index.to(device), count, scales)


def _outputs(module: torch.nn.Module, batch: EncodedBatch) -> tuple[torch.Tensor,
                                                                     torch.Tensor | None]:
    """``(logits (B, n_max) or values (B,), real-node mask (B, n_max) or None)``."""
    out = module(batch.features, batch.adjacency, batch.graph_index,
                 batch.count if batch.graph_index is not None else None)
    if batch.graph_index is None or getattr(module, "head", "node") == "value":
        return out, None
    return pad_by_graph(out, batch.graph_index, batch.count)


# -- the data a run trains on ----------------------------------------------------------

@dataclass
class _Data:
    """Examples of one side (training or validation), kept for the chosen head."""

    graphs: list[Graph]
    owner: np.ndarray  # (N,) index into graphs
    row: np.ndarray  # (N,) row in sets[owner]
    sets: list[ExampleSet]
    dropped: int = 0

    def __len__(self) -> int:
        return int(self.owner.size)


def _allowed(head: str, graph: Graph, examples: ExampleSet, rows: np.ndarray) -> np.ndarray:
    """Bool ``(len(rows), n)``: the choices the node head may pick for each example."""
    if head == "next":
        return np.asarray(examples.mandatory[rows])
    out = np.zeros((rows.size, graph.n), bool)
    for k, u in enumerate(examples.current[rows].tolist()):
        out[k, np.asarray(graph.neighbours(u), dtype=np.int64)] = True
    return out


def _labels(head: str, examples: ExampleSet) -> np.ndarray:
    return examples.next_mandatory if head == "next" else examples.first_step


def _select(head: str, parts: Parts) -> _Data:
    graphs, sets, owners, rows, dropped = [], [], [], [], 0
    for g, (graph, examples) in enumerate(parts):
        if examples.n != graph.n or examples.graph_fingerprint != graph.fingerprint():
            raise InputError(f"the examples were made on another graph "
                             f"({examples.graph_fingerprint[:12]}, this graph is "
                             f"{graph.fingerprint()[:12]})", field="graph_fingerprint")
        index = np.arange(len(examples))
        if head == "value":
            keep = np.isfinite(examples.value)
        else:
            labels = _labels(head, examples)
            keep = labels >= 0
            if keep.any():
                allowed = _allowed(head, graph, examples, index[keep])
                ok = allowed.sum(axis=1) >= 2
                ok &= allowed[np.arange(ok.size), labels[keep]]
                keep[np.flatnonzero(keep)[~ok]] = False
        dropped += int((~keep).sum())
        graphs.append(graph)
        sets.append(examples)
        owners.append(np.full(int(keep.sum()), g, np.int64))
        rows.append(index[keep])
    return _Data(graphs, np.concatenate(owners), np.concatenate(rows), sets, dropped)


def _as_parts(data: ExampleSet | Parts, graph: Graph | None, what: str) -> list[tuple[Graph,
                                                                                    ExampleSet]]:
    if isinstance(data, ExampleSet):
        if graph is None:
            raise ValueError(f"{what}: an ExampleSet needs graph=")
        return [(graph, data)]
    parts = list(data)
    if not parts:
        raise ValueError(f"{what}: no graphs")
    return parts


# -- the report ------------------------------------------------------------------------

@dataclass
class TrainingReport:
    """What a training run did (see :func:`train_model`).  ``history`` has one dict
    per epoch: ``epoch``, ``train_loss``, ``train_accuracy``, ``validation_loss``,
    ``validation_accuracy`` (``nan`` for the value head), ``seconds``, ``steps``."""

    architecture: str
    head: str
    hyperparameters: dict[str, Any]
    best_validation_loss: float
    best_validation_accuracy: float
    best_epoch: int
    epochs: int
    steps: int
    seconds: float
    train_examples: int
    validation_examples: int
    dropped_examples: int
    device: str
    stopped: str  # "max_epochs", "early_stopping", "time_limit", "already_done"
    history: list[dict[str, float]] = field(default_factory=list)
    checkpoint: Path | None = None
    resume_file: Path | None = None
    curves: Path | None = None
    resumed_from_epoch: int = 0
    value_scale: float | None = None
    #: node heads: ``|M| -> (validation examples, accuracy)`` of the best network
    validation_accuracy_by_size: dict[int, tuple[int, float]] = field(default_factory=dict)

    @property
    def seconds_per_epoch(self) -> float:
        spent = [row["seconds"] for row in self.history]
        return float(np.mean(spent)) if spent else math.nan


# -- the loop --------------------------------------------------------------------------

def _batch_inputs(data: _Data, index: np.ndarray, architecture: str, head: str,
                  device: torch.device) -> tuple[EncodedBatch, np.ndarray, np.ndarray]:
    """Encoded batch, the choice mask (``(B, n_max)``, node heads) and the labels or
    raw values."""
    owner, row = data.owner[index], data.row[index]
    current = np.empty(index.size, np.int64)
    dest = np.empty(index.size, np.int64)
    masks: list[np.ndarray] = [None] * index.size  # type: ignore[list-item]
    labels = np.empty(index.size, np.float64 if head == "value" else np.int64)
    n_max = max(data.graphs[g].n for g in np.unique(owner).tolist())
    allowed = np.zeros((index.size, n_max), bool)
    for g in np.unique(owner).tolist():
        at = np.flatnonzero(owner == g)
        examples, rows = data.sets[g], row[at]
        current[at] = examples.current[rows]
        dest[at] = examples.dest[rows]
        for k, i in enumerate(at.tolist()):
            masks[i] = examples.mandatory[rows[k]]
        if head == "value":
            labels[at] = examples.value[rows]
        else:
            labels[at] = _labels(head, examples)[rows]
            allowed[at, :data.graphs[g].n] = _allowed(head, data.graphs[g], examples, rows)
    batch = encode_states(architecture, data.graphs, owner, current, dest, masks, device)
    return batch, allowed, labels


def _loss(module: torch.nn.Module, batch: EncodedBatch, allowed: np.ndarray,
          labels: np.ndarray, head: str, value_scale: float | None,
          device: torch.device) -> tuple[torch.Tensor, torch.Tensor | None]:
    """``(mean loss, correct (B,) bool or None)`` of one batch."""
    out, _ = _outputs(module, batch)
    if head == "value":
        unit = batch.scale if batch.scale is not None else np.full(labels.size, value_scale)
        target = torch.from_numpy(labels / unit).to(device=device, dtype=out.dtype)
        return torch.mean((out - target) ** 2), None
    mask = torch.from_numpy(allowed[:, :out.shape[1]]).to(device)
    log_p = masked_log_softmax(out, mask)
    target = torch.from_numpy(labels).to(device)
    loss = -log_p.gather(1, target[:, None]).squeeze(1).mean()
    correct = log_p.argmax(dim=1) == target
    return loss, correct


def _running(total: float, right: int, seen: int, head: str) -> str:
    """The progress note of a pass: mean loss (and accuracy) of the batches so far."""
    if not seen:
        return ""
    note = f"loss {total / seen:.4f}"
    return note if head == "value" else f"{note}, accuracy {right / seen:.1%}"


def _evaluate(module: torch.nn.Module, data: _Data, architecture: str, head: str,
              value_scale: float | None, device: torch.device,
              hits: list[np.ndarray] | None = None, *, label: str | None = None,
              stream: TextIO | None = None) -> tuple[float, float]:
    """Mean loss and accuracy (``nan`` for values) over ``data``, eval mode; ``hits``
    (node heads) receives the per-example correctness, batch by batch; ``label``: a
    progress line of that name on ``stream`` (stderr)."""
    if not len(data):
        return math.nan, math.nan
    from maneuver.progress import Progress

    module.eval()
    total, right = 0.0, 0
    bar = Progress(math.ceil(len(data) / EVAL_BATCH), label or "", stream=stream,
                   enabled=label is not None, min_interval=PROGRESS_SECONDS)
    with torch.no_grad():
        for start in range(0, len(data), EVAL_BATCH):
            index = np.arange(start, min(start + EVAL_BATCH, len(data)))
            batch, allowed, labels = _batch_inputs(data, index, architecture, head, device)
            loss, correct = _loss(module, batch, allowed, labels, head, value_scale, device)
            total += float(loss) * index.size
            if correct is not None:
                right += int(correct.sum())
                if hits is not None:
                    hits.append(correct.cpu().numpy())
            bar.advance(note=_running(total, right, int(index[-1]) + 1, head))
    bar.close()
    accuracy = math.nan if head == "value" else right / len(data)
    return total / len(data), accuracy


def accuracy_by_size(module: torch.nn.Module, data: _Data, architecture: str, head: str,
                     device: torch.device, *, label: str | None = None,
                     stream: TextIO | None = None) -> dict[int, tuple[int, float]]:
    """``|M| -> (examples, accuracy)`` of a node head over ``data`` (``|M|``: the
    remaining mandatory nodes of the example): where the network is right and where
    not, since backwards A* data is dominated by small ``|M|``."""
    hits: list[np.ndarray] = []
    _evaluate(module, data, architecture, head, None, device, hits, label=label,
              stream=stream)
    if not hits:
        return {}
    correct = np.concatenate(hits)
    by_example = np.empty(len(data), np.int64)
    for g, examples in enumerate(data.sets):
        at = np.flatnonzero(data.owner == g)
        by_example[at] = examples.mandatory[data.row[at]].sum(axis=1)
    return {int(k): (int((by_example == k).sum()), float(correct[by_example == k].mean()))
            for k in np.unique(by_example).tolist()}


def fold_value_scale(module: torch.nn.Module, scale: float) -> dict[str, torch.Tensor]:
    """The state dict of a per-graph value network trained on ``cost / scale`` with its
    output layer multiplied by ``scale``: the saved network predicts costs."""
    state = {key: value.detach().clone() for key, value in module.state_dict().items()}
    for key in ("output.weight", "output.bias"):
        if key in state:
            state[key] = state[key] * scale
    return state


def train_model(data: ExampleSet | Parts, validation: ExampleSet | Parts | None = None, *,
                graph: Graph | None = None, architecture: str = PER_GRAPH,
                head: str = "next", hyperparameters: dict[str, Any] | None = None,
                lr: float = 1e-4, batch_size: int = 256, max_epochs: int = 100,
                patience: int = 5, device: str = "cpu", seed: int = 0,
                checkpoint_path: str | os.PathLike[str] | None = None, resume: bool = False,
                progress: bool = True, stream: TextIO | None = None,
                data_summary: dict[str, Any] | None = None,
                curves: bool = True, max_seconds: float | None = None,
                on_epoch: Callable[[dict[str, float]], None] | None = None) -> TrainingReport:
    """Train a GCN of ``architecture`` for ``head`` and keep the best by validation loss.

    ``data``: an :class:`ExampleSet` of ``graph`` or a list of ``(graph, ExampleSet)``
    (the agnostic model across graphs; batches mix them).  ``validation`` the same;
    ``None`` splits ``data`` 80/20 by root instance (:meth:`ExampleSet.split`, seed
    ``seed``).  ``hyperparameters`` override :func:`~.models.default_hyperparameters`
    (width 100, depth 3, dropout 0.1, batch norm).  Adam with learning rate ``lr``;
    stops after ``max_epochs`` epochs or ``patience`` epochs without a lower validation
    loss.  ``checkpoint_path``: the best network is written there (and the resume file
    and curves beside it); ``resume=True`` continues from the resume file.
    ``data_summary`` joins the checkpoint's training metadata (how the data was made).
    ``max_seconds``: no new epoch starts once the training seconds (resumed runs
    included) reach it (``stopped = "time_limit"``).  ``on_epoch(row)`` is called
    after each epoch's files are written.
    """
    if architecture not in ARCHITECTURES:
        raise ValueError(f"architecture must be one of {ARCHITECTURES}, got {architecture!r}")
    if head not in HEADS:
        raise ValueError(f"head must be one of {HEADS}, got {head!r}")
    if batch_size < 1 or max_epochs < 1 or patience < 1:
        raise ValueError("batch_size, max_epochs and patience must be >= 1")
    if not (lr >= 0 and math.isfinite(lr)):
        raise ValueError(f"lr must be a finite number >= 0, got {lr!r}")
    if resume and checkpoint_path is None:
        raise ValueError("resume needs checkpoint_path (the resume file lies beside it)")
    stream = stream if stream is not None else sys.stderr
    torch_device = resolve_device(device)
    parts = _as_parts(data, graph, "data")
    if validation is None:
        pairs = [(g, s.split(0.8, seed)) for g, s in parts]
        parts = [(g, tv[0]) for g, tv in pairs]
        val_parts = [(g, tv[1]) for g, tv in pairs]
    else:
        val_parts = _as_parts(validation, graph, "validation")
    if architecture == PER_GRAPH:
        fingerprints = {g.fingerprint() for g, _ in [*parts, *val_parts]}
        if len(fingerprints) != 1:
            raise ValueError(f"a {PER_GRAPH!r} model trains on one graph; got "
                             f"{len(fingerprints)} (use {AGNOSTIC!r})")
    train_data, val_data = _select(head, parts), _select(head, val_parts)
    if not len(train_data):
        raise InputError(f"no training example with two choices or more for head {head!r}",
                         field="examples")
    hyper = default_hyperparameters(architecture, parts[0][0],
                                    head="value" if head == "value" else "node",
                                    **(hyperparameters or {}))
    value_scale = None
    if head == "value" and architecture == PER_GRAPH:
        values = np.concatenate([s.value[train_data.row[train_data.owner == g]]
                                 for g, s in enumerate(train_data.sets)])
        value_scale = float(max(values.max(), 1e-12))
    fingerprint = parts[0][0].fingerprint() if architecture == PER_GRAPH else None
    config = {"architecture": architecture, "head": head, "hyperparameters": dict(hyper),
              "lr": float(lr), "batch_size": int(batch_size), "seed": int(seed),
              "train_examples": len(train_data), "validation_examples": len(val_data),
              "graphs": sorted(g.fingerprint() for g, _ in parts)}

    torch.manual_seed(seed)
    module = build_itinerary_gcn(**hyper).to(torch_device)
    optimizer = torch.optim.Adam(module.parameters(), lr=lr)
    checkpoint = None if checkpoint_path is None else Path(checkpoint_path)
    resume_file = None if checkpoint is None else resume_path(checkpoint)
    history: list[dict[str, float]] = []
    best = {"loss": math.inf, "accuracy": math.nan, "epoch": 0}
    bad_epochs, steps, spent, first_epoch = 0, 0, 0.0, 1
    best_state: dict[str, torch.Tensor] | None = None
    stopped = "max_epochs"
    if resume:
        payload = load_resume(resume_file, format_name=RESUME_FORMAT,
                              version=RESUME_VERSION, config=config,
                              what="training resume file")
        module.load_state_dict(payload["model"])
        optimizer.load_state_dict(payload["optimizer"])
        torch.set_rng_state(payload["torch_rng"])
        if torch_device.type == "cuda" and payload.get("cuda_rng") is not None:
            torch.cuda.set_rng_state_all(payload["cuda_rng"])
        history = [dict(row) for row in payload["history"]]
        best = dict(payload["best"])
        bad_epochs, steps = int(payload["bad_epochs"]), int(payload["steps"])
        spent = float(payload["seconds"])
        first_epoch = int(payload["epoch"]) + 1
        best_state = payload.get("best_model")
        stopped = str(payload.get("stopped", "max_epochs"))
        if value_scale is not None:
            value_scale = float(payload["value_scale"])
    resumed_from = first_epoch - 1
    summary_extra = dict(data_summary or {})

    def write_best(epoch: int) -> None:
        if checkpoint is None:
            return
        state = (fold_value_scale(module, value_scale) if value_scale is not None
                 else module.state_dict())
        summary = training_summary(
            instances=len(train_data) + len(val_data), seconds=round(spent, 3), seed=seed,
            epochs=epoch, steps=steps, target={"next": "next_mandatory",
                                               "first": "first_step", "value": "value"}[head],
            train_examples=len(train_data), validation_examples=len(val_data),
            validation_loss=best["loss"],
            validation_accuracy=None if math.isnan(best["accuracy"]) else best["accuracy"],
            lr=float(lr), batch_size=int(batch_size), device=str(torch_device),
            value_scale=value_scale, **summary_extra)
        save_itinerary_checkpoint(checkpoint, state, hyper, architecture, fingerprint,
                                  summary)

    def write_resume(epoch: int) -> None:
        if resume_file is None:
            return
        save_resume({
            "format": RESUME_FORMAT, "version": RESUME_VERSION, "config": config,
            "epoch": epoch, "model": module.state_dict(), "optimizer": optimizer.state_dict(),
            "torch_rng": torch.get_rng_state(),
            "cuda_rng": (torch.cuda.get_rng_state_all() if torch_device.type == "cuda"
                         else None),
            "history": history, "best": best, "bad_epochs": bad_epochs, "steps": steps,
            "seconds": spent, "stopped": stopped, "value_scale": value_scale,
            "best_model": best_state}, resume_file)

    epoch = first_epoch - 1
    finished = stopped == "early_stopping" or first_epoch > max_epochs
    if finished and resume:
        stopped = "already_done" if stopped != "early_stopping" else stopped
    from maneuver.progress import Progress

    per_epoch = math.ceil(len(train_data) / batch_size)
    try:
        while not finished and epoch < max_epochs:
            if max_seconds is not None and spent >= max_seconds:
                stopped = "time_limit"
                break
            epoch += 1
            started = time.perf_counter()
            module.train()
            order = np.random.default_rng([seed, epoch]).permutation(len(train_data))
            total, right, seen = 0.0, 0, 0
            # a log gets a line every PROGRESS_SECONDS at most (and the last one)
            bar = Progress(per_epoch, f"training epoch {epoch}/{max_epochs}", stream=stream,
                           enabled=progress, min_interval=PROGRESS_SECONDS)
            try:
                for start in range(0, len(train_data), batch_size):
                    index = order[start:start + batch_size]
                    batch, allowed, labels = _batch_inputs(train_data, index, architecture,
                                                           head, torch_device)
                    loss, correct = _loss(module, batch, allowed, labels, head, value_scale,
                                          torch_device)
                    optimizer.zero_grad(set_to_none=True)
                    loss.backward()
                    optimizer.step()
                    steps += 1
                    total += float(loss.detach()) * index.size
                    seen += index.size
                    if correct is not None:
                        right += int(correct.sum())
                    bar.advance(note=_running(total, right, seen, head))
            finally:
                bar.close()
            val_loss, val_accuracy = _evaluate(
                module, val_data, architecture, head, value_scale, torch_device,
                label=f"validation epoch {epoch}/{max_epochs}" if progress else None,
                stream=stream)
            seconds = time.perf_counter() - started
            spent += seconds
            row = {"epoch": epoch, "train_loss": total / len(train_data),
                   "train_accuracy": math.nan if head == "value" else right / len(train_data),
                   "validation_loss": val_loss, "validation_accuracy": val_accuracy,
                   "seconds": seconds, "steps": steps}
            history.append(row)
            improved = val_loss < best["loss"] or (not len(val_data) and epoch == 1)
            if improved:
                best = {"loss": val_loss, "accuracy": val_accuracy, "epoch": epoch}
                best_state = {k: v.detach().clone() for k, v in module.state_dict().items()}
                bad_epochs = 0
                write_best(epoch)
            else:
                bad_epochs += 1
            if bad_epochs >= patience:
                stopped = "early_stopping"
                finished = True
            write_resume(epoch)
            if progress:
                left = spent / epoch * (max_epochs - epoch)
                if max_seconds is not None:
                    left = min(left, max(0.0, max_seconds - spent))
                stream.write(_epoch_line(row, head, improved)
                             + (f", ~{clock(left)} left at most"
                                if epoch < max_epochs and not finished else "")
                             + "\n")
                stream.flush()
            if on_epoch is not None:
                on_epoch(row)
    except KeyboardInterrupt:
        done = len(history)
        where = (f"best checkpoint {checkpoint} (epoch {best['epoch']}), resume file "
                 f"{resume_file} (after epoch {done}); rerun with --resume to continue"
                 if checkpoint is not None and done else "nothing saved yet")
        stream.write(f"training interrupted in epoch {epoch}: {where}\n")
        stream.flush()
        raise
    by_size: dict[int, tuple[int, float]] = {}
    if head != "value" and best_state is not None and len(val_data):
        evaluator = build_itinerary_gcn(**hyper).to(torch_device)
        evaluator.load_state_dict(best_state)
        by_size = accuracy_by_size(evaluator, val_data, architecture, head, torch_device,
                                   label="evaluation by |M|" if progress else None,
                                   stream=stream)
    curves_file = None
    if curves and checkpoint is not None and history:
        curves_file = write_training_curves(history, curves_path(checkpoint), head)
    return TrainingReport(
        architecture=architecture, head=head, hyperparameters=hyper,
        best_validation_loss=float(best["loss"]), best_validation_accuracy=float(
            best["accuracy"]), best_epoch=int(best["epoch"]), epochs=len(history),
        steps=steps, seconds=spent, train_examples=len(train_data),
        validation_examples=len(val_data), dropped_examples=train_data.dropped
        + val_data.dropped, device=str(torch_device), stopped=stopped, history=history,
        checkpoint=checkpoint if best["epoch"] else None, resume_file=resume_file,
        curves=curves_file, resumed_from_epoch=resumed_from, value_scale=value_scale,
        validation_accuracy_by_size=by_size)


def _epoch_line(row: dict[str, float], head: str, improved: bool) -> str:
    text = (f"epoch {int(row['epoch'])}: train loss {row['train_loss']:.4f}, "
            f"validation loss {row['validation_loss']:.4f}")
    if head != "value":
        text += (f", train accuracy {row['train_accuracy']:.1%}, validation accuracy "
                 f"{row['validation_accuracy']:.1%}")
    text += f", {row['seconds']:.1f} s"
    return text + (" (best so far)" if improved else "")


def write_training_curves(history: Sequence[dict[str, float]], path: Path,
                          head: str = "next") -> Path | None:
    """Loss (and accuracy, node heads) per epoch, training vs validation, as a PNG like
    Figures 3.2-3.3; ``None`` (with a warning from :func:`pyplot_or_none`) without
    matplotlib."""
    from maneuver.plotting import pyplot_or_none

    plt = pyplot_or_none()
    if plt is None:
        return None
    epochs = [row["epoch"] for row in history]
    panels = 1 if head == "value" else 2
    figure, axes = plt.subplots(1, panels, figsize=(5 * panels, 3.6), squeeze=False)
    loss_axis = axes[0][0]
    loss_axis.plot(epochs, [r["train_loss"] for r in history], label="training")
    loss_axis.plot(epochs, [r["validation_loss"] for r in history], label="validation")
    loss_axis.set_xlabel("epoch")
    loss_axis.set_ylabel("mean squared error" if head == "value" else "cross-entropy")
    loss_axis.set_title("loss")
    loss_axis.legend()
    if panels == 2:
        accuracy_axis = axes[0][1]
        accuracy_axis.plot(epochs, [r["train_accuracy"] for r in history], label="training")
        accuracy_axis.plot(epochs, [r["validation_accuracy"] for r in history],
                           label="validation")
        accuracy_axis.set_xlabel("epoch")
        accuracy_axis.set_ylabel("accuracy")
        accuracy_axis.set_ylim(0, 1)
        accuracy_axis.set_title(f"accuracy ({head} node)")
        accuracy_axis.legend()
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path
