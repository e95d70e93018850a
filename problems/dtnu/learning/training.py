"""The training loop of the DTNU MPNN (thesis §6.2.4.1, §6.2.6).

:func:`encode_examples` turns the examples of randomized simulations
(:mod:`.dataset`, §6.2.5) into graphs: each example's DTNU is encoded as the search's
root state (:func:`~.graph_encoding.encode_dtnu`), and each *active* node (the
unscheduled controllables, then WAIT: ``graph.active_names``) takes the label of its
child, ``labels[name]`` for a controllable and ``wait_label`` for WAIT.  An active
node without a label (a child the simulation did not develop, or WAIT when the
d-OR node had none) is masked out of the loss and of the accuracies, and an example
without any labelled node is left out (counted in the report).

:func:`train_model` fits the network of :mod:`.models` with mini-batches of graphs
of different sizes (:func:`~.models.collate`: nodes stacked, message passing never
crosses graphs) and the thesis' loss, the mean binary cross-entropy over the labelled
active nodes (the "multi-class binary cross-entropy" of §6.2.4.1: each child is an
independent yes/no), by default with Adagrad at learning rate ``1e-4`` (§6.2.4.1;
``optimizer="adam"`` as an option).  The data is split 80/20 (thesis: 25k / 5k of
30k DTNUs, §6.2.6) unless a validation set is given.

Two validation accuracies, both of the best network so far:

- ``node accuracy``: per labelled active node, probability ``>= 0.5`` equals the
  label (what the thesis reports: 84%);
- ``top-1 accuracy``: per DTNU with at least one R-TDC child, the labelled child of
  highest probability is R-TDC.  This is the quantity the guided search depends on
  (MPNN-TS visits that child first), and it is not implied by the node accuracy:
  with mostly-0 labels, predicting 0 everywhere has a high node accuracy and a
  random top-1.

Files: the best network by validation loss is written atomically with
:func:`~.models.save_dtnu_checkpoint` (its metadata holds the training summary:
data size, ``nu``, ``tau``, seconds, device, both accuracies); early stopping after
``patience`` epochs without a lower validation loss.  Beside it,
``<stem>.resume.pt`` holds plain data only (tensors, numbers, lists and dicts: the
model and optimizer states, the epoch, the torch RNG state, the history, the best so
far and its weights), rewritten atomically after every epoch and read with
``torch.load(weights_only=True)``; ``resume=True`` continues exactly (the shuffle of
epoch ``e`` is drawn from ``(seed, e)``).  A ``KeyboardInterrupt`` says where the
best checkpoint and the resume file are, then propagates.  Loss and accuracy curves
go to ``<stem>.curves.png`` when matplotlib is installed.

**Threads.**  ``threads`` (default 1 on the CPU) sets ``torch.set_num_threads``
during training and restores it after: these graphs are small (tens of nodes), and
on a shared machine torch's intra-op threads mostly wait for each other (one thread
was about 100 times faster than two on the development machine); on a GPU the
setting only affects the host side and is left alone unless given.

This module imports torch: only the training command imports it.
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
from maneuver.plugins.learning.mpnn import default_optimizer, masked_bce_with_logits
from maneuver.plugins.learning.resume import (
    curves_path,
    load_resume,
    resume_path,
    save_resume,
)
from maneuver.problems.dtnu.learning.dataset import Example
from maneuver.problems.dtnu.learning.graph_encoding import GraphArrays, encode_dtnu
from maneuver.problems.dtnu.learning.models import (
    build_dtnu_mpnn,
    collate,
    default_hyperparameters,
    save_dtnu_checkpoint,
    torch_threads,
)

__all__ = ["OPTIMIZERS", "EncodedExamples", "TrainingReport", "curves_path",
           "encode_examples", "resume_path", "train_model", "write_training_curves"]

OPTIMIZERS = ("adagrad", "adam")
RESUME_FORMAT = "maneuver-dtnu-mpnn-resume"
RESUME_VERSION = 1


# -- examples -> graphs ---------------------------------------------------------------


@dataclass
class EncodedExamples:
    """Graphs with per-node ``labels`` (float32, 0 where unlabelled) and ``labelled``
    masks (bool: an active node whose child has a label).  ``dropped``: examples left
    out because none of their active nodes has a label."""

    graphs: list[GraphArrays] = field(default_factory=list)
    labels: list[np.ndarray] = field(default_factory=list)
    labelled: list[np.ndarray] = field(default_factory=list)
    dropped: int = 0

    def __len__(self) -> int:
        return len(self.graphs)

    @property
    def nodes(self) -> int:
        """Labelled active nodes in all."""
        return int(sum(int(m.sum()) for m in self.labelled))

    @property
    def ones(self) -> int:
        """Labelled active nodes whose child is R-TDC."""
        return int(sum(float(y[m].sum()) for y, m in zip(self.labels, self.labelled,
                                                         strict=True)))

    def subset(self, index: Sequence[int] | np.ndarray) -> EncodedExamples:
        return EncodedExamples([self.graphs[i] for i in index],
                               [self.labels[i] for i in index],
                               [self.labelled[i] for i in index])

    def split(self, train_fraction: float = 0.8, seed: int = 0,
              ) -> tuple[EncodedExamples, EncodedExamples]:
        """A random ``train_fraction`` / rest split (thesis 25k / 5k, §6.2.6)."""
        if not 0.0 < train_fraction < 1.0:
            raise ValueError(f"train_fraction must lie in (0, 1), got {train_fraction!r}")
        order = np.random.default_rng([seed, 0x5A17]).permutation(len(self))
        cut = round(train_fraction * len(self))
        return self.subset(order[:cut]), self.subset(order[cut:])


def encode_example(example: Example) -> tuple[GraphArrays, np.ndarray, np.ndarray]:
    """The graph of ``example``'s DTNU and its per-node labels and labelled mask."""
    graph = encode_dtnu(example.dtnu)
    labels = np.zeros(graph.n_nodes, dtype=np.float32)
    labelled = np.zeros(graph.n_nodes, dtype=bool)
    positions = np.flatnonzero(graph.active)
    if len(positions) != len(graph.active_names):
        raise ValueError("graph encoding: active mask and active_names disagree")
    for node, name in zip(positions, graph.active_names, strict=True):
        value = example.wait_label if name is None else example.labels.get(name)
        if value is not None:
            labels[node] = float(value)
            labelled[node] = True
    return graph, labels, labelled


def encode_examples(examples: Sequence[Example]) -> EncodedExamples:
    """Every example with at least one labelled active node, encoded (module doc)."""
    encoded = EncodedExamples()
    for example in examples:
        graph, labels, labelled = encode_example(example)
        if not labelled.any():
            encoded.dropped += 1
            continue
        encoded.graphs.append(graph)
        encoded.labels.append(labels)
        encoded.labelled.append(labelled)
    return encoded


# -- one batch, one evaluation ---------------------------------------------------------


def _batch(data: EncodedExamples, index: Sequence[int] | np.ndarray,
           device: torch.device) -> tuple[Any, torch.Tensor, torch.Tensor]:
    """The collated graphs of ``index``, their labels ``(N,)`` and loss mask ``(N,)``."""
    graphs = [data.graphs[i] for i in index]
    batch, _active = collate(graphs, device)
    labels = torch.from_numpy(np.concatenate([data.labels[i] for i in index])).to(device)
    mask = torch.from_numpy(np.concatenate([data.labelled[i] for i in index])).to(device)
    return batch, labels, mask


def _forward(module: torch.nn.Module, batch: Any) -> torch.Tensor:
    return module(batch.node_features, batch.edge_index, batch.edge_features)


@dataclass(frozen=True)
class Evaluation:
    """Validation figures of one network: mean loss per labelled node, node accuracy
    (threshold 0.5) and top-1 accuracy (module doc; ``nan`` when no DTNU has an R-TDC
    child), and how many DTNUs the top-1 counted."""

    loss: float
    node_accuracy: float
    top1_accuracy: float
    top1_examples: int


def evaluate(module: torch.nn.Module, data: EncodedExamples, device: torch.device,
             batch_size: int = 256) -> Evaluation:
    """:class:`Evaluation` of ``module`` on ``data`` (eval mode, no gradient)."""
    if not len(data):
        return Evaluation(math.nan, math.nan, math.nan, 0)
    module.eval()
    loss_sum, nodes, right, top_hits, top_count = 0.0, 0, 0, 0, 0
    with torch.no_grad():
        for start in range(0, len(data), batch_size):
            index = range(start, min(start + batch_size, len(data)))
            batch, labels, mask = _batch(data, index, device)
            logits = _forward(module, batch)
            count = int(mask.sum())
            loss_sum += float(masked_bce_with_logits(logits, labels, mask)) * count
            nodes += count
            right += int(((logits[mask] >= 0).float() == labels[mask]).sum())
            flat_logits = logits.cpu().numpy()
            offset = 0
            for i, size in zip(index, batch.sizes, strict=True):
                part = flat_logits[offset:offset + size]
                offset += size
                labelled, y = data.labelled[i], data.labels[i]
                if not (y[labelled] > 0.5).any():
                    continue
                candidates = np.flatnonzero(labelled)
                best = candidates[int(np.argmax(part[candidates]))]
                top_count += 1
                top_hits += int(y[best] > 0.5)
    return Evaluation(loss_sum / nodes, right / nodes,
                      top_hits / top_count if top_count else math.nan, top_count)


# -- files -----------------------------------------------------------------------------


# -- the loop --------------------------------------------------------------------------


@dataclass
class TrainingReport:
    """What :func:`train_model` did; accuracies are the best network's (by validation
    loss); ``stopped``: ``max_epochs``, ``early_stopping``, ``time_limit`` or
    ``already_done`` (a resume of a finished run)."""

    hyperparameters: dict[str, Any]
    optimizer: str
    best_epoch: int
    best_validation_loss: float
    node_accuracy: float
    top1_accuracy: float
    epochs: int
    steps: int
    seconds: float
    train_examples: int
    validation_examples: int
    dropped_examples: int
    labelled_nodes: int
    positive_nodes: int
    device: str
    stopped: str
    history: list[dict[str, float]]
    checkpoint: Path | None
    resume_file: Path | None
    curves: Path | None
    resumed_from_epoch: int

    @property
    def seconds_per_epoch_per_1000(self) -> float:
        """Training seconds per epoch per 1000 training examples (for sizing runs)."""
        if not self.history or not self.train_examples:
            return math.nan
        per_epoch = sum(r["seconds"] for r in self.history) / len(self.history)
        return 1000.0 * per_epoch / self.train_examples


def _by_index(examples: Sequence[Example]) -> list[Example]:
    """Examples in index order: a dataset generated in parallel lists them in the order
    jobs finished, and the split must not depend on it (a resume checks it)."""
    return sorted(examples, key=lambda example: example.index)


def _make_optimizer(name: str, parameters: Any, lr: float) -> torch.optim.Optimizer:
    if name == "adagrad":
        return default_optimizer(parameters, lr=lr)
    return torch.optim.Adam(parameters, lr=lr)


def train_model(data: Sequence[Example] | EncodedExamples,
                validation: Sequence[Example] | EncodedExamples | None = None, *,
                hyperparameters: dict[str, Any] | None = None, optimizer: str = "adagrad",
                lr: float = 1e-4, batch_size: int = 32, max_epochs: int = 100,
                patience: int = 10, device: str = "cpu", threads: int | None = None,
                seed: int = 0, checkpoint_path: str | os.PathLike[str] | None = None,
                resume: bool = False, progress: bool = True, stream: TextIO | None = None,
                data_summary: dict[str, Any] | None = None, curves: bool = True,
                max_seconds: float | None = None,
                on_epoch: Callable[[dict[str, float]], None] | None = None,
                ) -> TrainingReport:
    """Train the DTNU MPNN on ``data`` and keep the best network by validation loss.

    ``data``/``validation``: examples of :mod:`.dataset`, taken in index order (or
    already encoded, taken as given); ``validation=None`` splits ``data`` 80/20 with
    ``seed``.  ``hyperparameters``
    override :func:`~.models.default_hyperparameters` (thesis: 5 layers, width 32,
    edge MLPs of 128, residual, batch norm, dropout 0.1).  ``optimizer``
    ``"adagrad"`` (thesis) or ``"adam"``, learning rate ``lr``; stops after
    ``max_epochs`` or ``patience`` epochs without a lower validation loss, or when
    the training seconds (resumed runs included) reach ``max_seconds`` before an
    epoch.  ``threads``: torch threads while training (``None``: 1 on the CPU, as set
    on a GPU; restored after).  ``checkpoint_path``: the best network goes there,
    the resume file and curves beside it; ``resume=True`` continues from the resume
    file.  ``data_summary`` joins the checkpoint's training metadata (``nu``,
    ``tau``, generation seconds...).  ``on_epoch(row)`` runs after each epoch's files
    are written.
    """
    if optimizer not in OPTIMIZERS:
        raise ValueError(f"optimizer must be one of {OPTIMIZERS}, got {optimizer!r}")
    for name, value in (("batch_size", batch_size), ("max_epochs", max_epochs),
                        ("patience", patience)):
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    if not (lr > 0 and math.isfinite(lr)):
        raise ValueError(f"lr must be a finite number > 0, got {lr!r}")
    if threads is not None and (not isinstance(threads, int) or threads < 1):
        raise ValueError(f"threads must be an integer >= 1, got {threads!r}")
    if resume and checkpoint_path is None:
        raise ValueError("resume needs checkpoint_path (the resume file lies beside it)")
    torch_device = resolve_device(device)
    if threads is None and torch_device.type == "cpu":
        threads = 1
    train_data = data if isinstance(data, EncodedExamples) else encode_examples(
        _by_index(data))
    if validation is None:
        dropped = train_data.dropped
        train_data, val_data = train_data.split(0.8, seed)
    else:
        val_data = (validation if isinstance(validation, EncodedExamples)
                    else encode_examples(_by_index(validation)))
        dropped = train_data.dropped + val_data.dropped
    if not len(train_data):
        raise InputError("no training example with a labelled child", field="examples")
    with torch_threads(threads):
        return _train(train_data, val_data, dropped, hyperparameters, optimizer, lr,
                      batch_size, max_epochs, patience, torch_device, seed, checkpoint_path,
                      resume, progress, stream if stream is not None else sys.stderr,
                      data_summary, curves, max_seconds, on_epoch, threads)


def _train(train_data: EncodedExamples, val_data: EncodedExamples, dropped: int,
           hyperparameters: dict[str, Any] | None, optimizer_name: str, lr: float,
           batch_size: int, max_epochs: int, patience: int, torch_device: torch.device,
           seed: int, checkpoint_path: str | os.PathLike[str] | None, resume: bool,
           progress: bool, stream: TextIO, data_summary: dict[str, Any] | None,
           curves: bool, max_seconds: float | None,
           on_epoch: Callable[[dict[str, float]], None] | None,
           threads: int | None) -> TrainingReport:
    hyper = default_hyperparameters(**(hyperparameters or {}))
    config = {"hyperparameters": dict(hyper), "optimizer": optimizer_name, "lr": float(lr),
              "batch_size": int(batch_size), "seed": int(seed),
              "train_examples": len(train_data), "validation_examples": len(val_data),
              "labelled_nodes": train_data.nodes + val_data.nodes}
    torch.manual_seed(seed)
    module = build_dtnu_mpnn(**hyper).to(torch_device)
    optimizer = _make_optimizer(optimizer_name, module.parameters(), lr)
    checkpoint = None if checkpoint_path is None else Path(checkpoint_path)
    resume_file = None if checkpoint is None else resume_path(checkpoint)
    history: list[dict[str, float]] = []
    best: dict[str, float] = {"loss": math.inf, "node_accuracy": math.nan,
                              "top1_accuracy": math.nan, "epoch": 0}
    bad_epochs, steps, spent, first_epoch = 0, 0, 0.0, 1
    best_state: dict[str, torch.Tensor] | None = None
    stopped = "max_epochs"
    if resume:
        assert resume_file is not None
        payload = load_resume(resume_file, format_name=RESUME_FORMAT,
                              version=RESUME_VERSION, config=config,
                              what="DTNU MPNN training resume file")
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
    resumed_from = first_epoch - 1
    extra = dict(data_summary or {})

    def nan_to_none(value: float) -> float | None:
        return None if math.isnan(value) else float(value)

    def write_best(epoch: int) -> None:
        if checkpoint is None or best_state is None:
            return
        summary = training_summary(
            instances=len(train_data) + len(val_data), seconds=round(spent, 3), seed=seed,
            epochs=epoch, steps=steps, target="rtdc_child",
            train_examples=len(train_data), validation_examples=len(val_data),
            labelled_nodes=config["labelled_nodes"],
            validation_loss=nan_to_none(best["loss"]),
            validation_node_accuracy=nan_to_none(best["node_accuracy"]),
            validation_top1_accuracy=nan_to_none(best["top1_accuracy"]),
            optimizer=optimizer_name, lr=float(lr), batch_size=int(batch_size),
            device=str(torch_device), threads=threads, **extra)
        save_dtnu_checkpoint(checkpoint, best_state, hyper, summary)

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
            "seconds": spent, "stopped": stopped, "best_model": best_state}, resume_file)

    from maneuver.progress import Progress

    epoch = first_epoch - 1
    finished = stopped == "early_stopping" or first_epoch > max_epochs
    if finished and resume and stopped != "early_stopping":
        stopped = "already_done"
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
            total, nodes = 0.0, 0
            bar = Progress(per_epoch, f"epoch {epoch}/{max_epochs}", stream=stream,
                           enabled=progress and bool(getattr(stream, "isatty", bool)()))
            try:
                for start in range(0, len(train_data), batch_size):
                    index = order[start:start + batch_size]
                    batch, labels, mask = _batch(train_data, index, torch_device)
                    if batch.node_features.shape[0] < 2 and hyper["batch_norm"]:
                        continue  # batch norm needs two nodes in training mode
                    loss = masked_bce_with_logits(_forward(module, batch), labels, mask)
                    optimizer.zero_grad(set_to_none=True)
                    loss.backward()
                    optimizer.step()
                    steps += 1
                    count = int(mask.sum())
                    total += float(loss.detach()) * count
                    nodes += count
                    bar.advance()
            finally:
                bar.close()
            result = evaluate(module, val_data, torch_device)
            seconds = time.perf_counter() - started
            spent += seconds
            row = {"epoch": epoch, "train_loss": total / nodes if nodes else math.nan,
                   "validation_loss": result.loss,
                   "validation_node_accuracy": result.node_accuracy,
                   "validation_top1_accuracy": result.top1_accuracy,
                   "seconds": seconds, "steps": steps}
            history.append(row)
            improved = result.loss < best["loss"] or (not len(val_data) and epoch == 1)
            if improved:
                best = {"loss": result.loss, "node_accuracy": result.node_accuracy,
                        "top1_accuracy": result.top1_accuracy, "epoch": epoch}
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
                stream.write(_epoch_line(row, improved) + "\n")
                stream.flush()
            if on_epoch is not None:
                on_epoch(row)
    except KeyboardInterrupt:
        done = len(history)
        where = (f"best checkpoint {checkpoint} (epoch {int(best['epoch'])}), resume file "
                 f"{resume_file} (after epoch {done}); rerun with --resume to continue"
                 if checkpoint is not None and done else "nothing saved yet")
        stream.write(f"training interrupted in epoch {epoch}: {where}\n")
        stream.flush()
        raise
    curves_file = None
    if curves and checkpoint is not None and history:
        curves_file = write_training_curves(history, curves_path(checkpoint))
    return TrainingReport(
        hyperparameters=hyper, optimizer=optimizer_name, best_epoch=int(best["epoch"]),
        best_validation_loss=float(best["loss"]),
        node_accuracy=float(best["node_accuracy"]),
        top1_accuracy=float(best["top1_accuracy"]), epochs=len(history), steps=steps,
        seconds=spent, train_examples=len(train_data), validation_examples=len(val_data),
        dropped_examples=dropped, labelled_nodes=config["labelled_nodes"],
        positive_nodes=train_data.ones + val_data.ones, device=str(torch_device),
        stopped=stopped, history=history,
        checkpoint=checkpoint if best["epoch"] and checkpoint is not None else None,
        resume_file=resume_file, curves=curves_file, resumed_from_epoch=resumed_from)


def _epoch_line(row: dict[str, float], improved: bool) -> str:
    text = (f"epoch {int(row['epoch'])}: train loss {row['train_loss']:.4f}, "
            f"validation loss {row['validation_loss']:.4f}, node accuracy "
            f"{row['validation_node_accuracy']:.1%}, top-1 accuracy "
            f"{row['validation_top1_accuracy']:.1%}, {row['seconds']:.1f} s")
    return text + (" (best so far)" if improved else "")


def write_training_curves(history: Sequence[dict[str, float]], path: Path) -> Path | None:
    """Loss and validation accuracies (node, top-1) per epoch as a PNG; ``None`` (with
    a warning from :func:`~maneuver.plotting.pyplot_or_none`) without matplotlib."""
    from maneuver.plotting import pyplot_or_none

    plt = pyplot_or_none()
    if plt is None:
        return None
    epochs = [row["epoch"] for row in history]
    figure, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    axes[0].plot(epochs, [r["train_loss"] for r in history], label="training")
    axes[0].plot(epochs, [r["validation_loss"] for r in history], label="validation")
    axes[0].set_xlabel("epoch")
    axes[0].set_ylabel("binary cross-entropy")
    axes[0].set_title("loss")
    axes[0].legend()
    axes[1].plot(epochs, [r["validation_node_accuracy"] for r in history],
                 label="node (threshold 0.5)")
    axes[1].plot(epochs, [r["validation_top1_accuracy"] for r in history],
                 label="top-1 child R-TDC")
    axes[1].set_xlabel("epoch")
    axes[1].set_ylabel("validation accuracy")
    axes[1].set_ylim(0, 1)
    axes[1].set_title("accuracy")
    axes[1].legend()
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path
