"""The training loop of the DTNU MPNN (thesis §6.2.4.1, §6.2.6).

:func:`encode_examples` (:mod:`.labelled_graphs`) turns the examples of randomized
simulations (:mod:`.dataset`, §6.2.5) into graphs whose active nodes carry their
child's label; an example without any labelled node is left out (counted in the
report).

:func:`train_model` fits the network of :mod:`.networks` with mini-batches of graphs
of different sizes (:func:`~.networks.collate`: nodes stacked, message passing never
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

Files: the epochs run on the shared trainer (:mod:`maneuver.plugins.learning.trainer`).
The best network by validation loss is written atomically with
:func:`~.networks.save_dtnu_checkpoint` (its metadata holds the training summary:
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
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import torch

from maneuver.errors import InputError
from maneuver.plugins.learning import trainer
from maneuver.plugins.learning.arguments import require_one_of
from maneuver.plugins.learning.checkpoints import training_summary
from maneuver.plugins.learning.devices import resolve_device
from maneuver.plugins.learning.mpnn import default_optimizer, masked_bce_with_logits
from maneuver.plugins.learning.resume import curves_path, resume_path
from maneuver.plugins.learning.torch_state import (
    restore_training_state,
    torch_threads,
    training_state,
    weights_copy,
)
from maneuver.problems.dtnu.learning.dataset import Example
from maneuver.problems.dtnu.learning.labelled_graphs import (
    EncodedExamples,
    encode_example,
    encode_examples,
)
from maneuver.problems.dtnu.learning.networks import (
    build_dtnu_mpnn,
    collate,
    default_hyperparameters,
    save_dtnu_checkpoint,
)

__all__ = ["OPTIMIZERS", "EncodedExamples", "TrainingReport", "curves_path",
           "encode_example", "encode_examples", "resume_path", "train_model",
           "write_training_curves"]

OPTIMIZERS = ("adagrad", "adam")
RESUME_FORMAT = "maneuver-dtnu-mpnn-resume"
RESUME_VERSION = 1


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
    override :func:`~.networks.default_hyperparameters` (thesis: 5 layers, width 32,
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
    require_one_of("optimizer", optimizer, OPTIMIZERS)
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
    setup = _Setup(hyper=default_hyperparameters(**(hyperparameters or {})),
                   optimizer=optimizer, lr=lr, batch_size=batch_size, seed=seed,
                   device=torch_device, threads=threads,
                   checkpoint=None if checkpoint_path is None else Path(checkpoint_path),
                   progress=progress, stream=stream if stream is not None else sys.stderr,
                   summary=dict(data_summary or {}))
    with torch_threads(threads):
        return _train(train_data, val_data, dropped, setup, max_epochs, patience, resume,
                      curves, max_seconds, on_epoch)


@dataclass(frozen=True)
class _Setup:
    """The options of one MPNN run, as :func:`train_model` checked them."""

    hyper: dict[str, Any]
    optimizer: str
    lr: float
    batch_size: int
    seed: int
    device: torch.device
    threads: int | None
    checkpoint: Path | None
    progress: bool
    stream: TextIO
    summary: dict[str, Any]


class _MpnnEpochs:
    """The MPNN's part of the shared trainer (:mod:`maneuver.plugins.learning.trainer`):
    mini-batches of graphs, the masked binary cross-entropy of §6.2.4.1, the two
    validation accuracies, the best network's weights and checkpoint."""

    def __init__(self, train_data: EncodedExamples, val_data: EncodedExamples,
                 setup: _Setup, max_epochs: int) -> None:
        self.train_data, self.val_data, self.setup = train_data, val_data, setup
        self.max_epochs = max_epochs
        torch.manual_seed(setup.seed)
        self.module = build_dtnu_mpnn(**setup.hyper).to(setup.device)
        self.optimizer = _make_optimizer(setup.optimizer, self.module.parameters(), setup.lr)
        self.steps = 0
        self.best_state: dict[str, torch.Tensor] | None = None
        self.config = {"hyperparameters": dict(setup.hyper), "optimizer": setup.optimizer,
                       "lr": float(setup.lr), "batch_size": int(setup.batch_size),
                       "seed": int(setup.seed), "train_examples": len(train_data),
                       "validation_examples": len(val_data),
                       "labelled_nodes": train_data.nodes + val_data.nodes}

    def task(self) -> trainer.TrainingTask:
        return trainer.TrainingTask(
            train_epoch=self.train_epoch, evaluate=self.evaluate, state=self.state,
            load_state=self.load_state, epoch_line=self.epoch_line,
            keep_best=self.keep_best, save_checkpoint=self.save_checkpoint,
            write_curves=write_training_curves, shuffle=len(self.train_data),
            validated=bool(len(self.val_data)),
            initial_best={"loss": math.inf, "node_accuracy": math.nan,
                          "top1_accuracy": math.nan, "epoch": 0})

    def train_epoch(self, epoch: int, order: np.ndarray | None,
                    clock: trainer.TrainingClock) -> trainer.Row:
        from maneuver.progress import Progress

        setup, data = self.setup, self.train_data
        self.module.train()
        total, nodes = 0.0, 0
        stream = setup.stream
        bar = Progress(math.ceil(len(data) / setup.batch_size),
                       f"epoch {epoch}/{self.max_epochs}", stream=stream,
                       enabled=setup.progress and bool(getattr(stream, "isatty", bool)()))
        with bar:
            for start in range(0, len(data), setup.batch_size):
                index = order[start:start + setup.batch_size]
                batch, labels, mask = _batch(data, index, setup.device)
                if batch.node_features.shape[0] < 2 and setup.hyper["batch_norm"]:
                    continue  # batch norm needs two nodes in training mode
                loss = masked_bce_with_logits(_forward(self.module, batch), labels, mask)
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                self.optimizer.step()
                self.steps += 1
                count = int(mask.sum())
                total += float(loss.detach()) * count
                nodes += count
                bar.advance()
        return {"epoch": epoch, "train_loss": total / nodes if nodes else math.nan,
                "steps": self.steps}

    def evaluate(self, epoch: int) -> trainer.Row:
        result = evaluate(self.module, self.val_data, self.setup.device)
        return {"validation_loss": result.loss,
                "validation_node_accuracy": result.node_accuracy,
                "validation_top1_accuracy": result.top1_accuracy}

    def keep_best(self, epoch: int, row: trainer.Row) -> dict[str, float]:
        self.best_state = weights_copy(self.module)
        return {"loss": row["validation_loss"],
                "node_accuracy": row["validation_node_accuracy"],
                "top1_accuracy": row["validation_top1_accuracy"], "epoch": epoch}

    def save_checkpoint(self, run: trainer.TrainingRun) -> None:
        setup, best = self.setup, run.best
        if setup.checkpoint is None or self.best_state is None:
            return
        summary = training_summary(
            instances=len(self.train_data) + len(self.val_data),
            seconds=round(run.seconds, 3), seed=setup.seed, epochs=run.epoch,
            steps=self.steps, target="rtdc_child", train_examples=len(self.train_data),
            validation_examples=len(self.val_data),
            labelled_nodes=self.config["labelled_nodes"],
            validation_loss=_nan_to_none(best["loss"]),
            validation_node_accuracy=_nan_to_none(best["node_accuracy"]),
            validation_top1_accuracy=_nan_to_none(best["top1_accuracy"]),
            optimizer=setup.optimizer, lr=float(setup.lr),
            batch_size=int(setup.batch_size), device=str(setup.device),
            threads=setup.threads, **setup.summary)
        save_dtnu_checkpoint(setup.checkpoint, self.best_state, setup.hyper, summary)

    def state(self, run: trainer.TrainingRun) -> dict[str, Any]:
        return {**training_state(self.module, self.optimizer, self.setup.device),
                "steps": self.steps, "best_model": self.best_state}

    def load_state(self, payload: dict[str, Any], run: trainer.TrainingRun) -> None:
        restore_training_state(payload, self.module, self.optimizer, self.setup.device)
        self.steps = int(payload["steps"])
        self.best_state = payload.get("best_model")

    def epoch_line(self, row: trainer.Row, improved: bool, note: str,
                   run: trainer.TrainingRun) -> str:
        return _epoch_line(row, improved)


def _nan_to_none(value: float) -> float | None:
    return None if math.isnan(value) else float(value)


def _train(train_data: EncodedExamples, val_data: EncodedExamples, dropped: int,
           setup: _Setup, max_epochs: int, patience: int, resume: bool,
           curves: bool, max_seconds: float | None,
           on_epoch: Callable[[dict[str, float]], None] | None) -> TrainingReport:
    """The epochs on the shared trainer, then the report."""
    epochs = _MpnnEpochs(train_data, val_data, setup, max_epochs)
    checkpoint = setup.checkpoint
    run = trainer.run_training(epochs.task(), trainer.DriverOptions(
        max_epochs=max_epochs, patience=patience, max_seconds=max_seconds,
        seed=setup.seed, checkpoint=checkpoint, resume=resume,
        resume_format=trainer.ResumeFormat(RESUME_FORMAT, RESUME_VERSION, epochs.config,
                                           what="DTNU MPNN training resume file"),
        curves=curves, progress=setup.progress, stream=setup.stream, on_epoch=on_epoch))
    best = run.best
    return TrainingReport(
        hyperparameters=setup.hyper, optimizer=setup.optimizer,
        best_epoch=int(best["epoch"]), best_validation_loss=float(best["loss"]),
        node_accuracy=float(best["node_accuracy"]),
        top1_accuracy=float(best["top1_accuracy"]), epochs=len(run.history),
        steps=epochs.steps, seconds=run.seconds, train_examples=len(train_data),
        validation_examples=len(val_data), dropped_examples=dropped,
        labelled_nodes=epochs.config["labelled_nodes"],
        positive_nodes=train_data.ones + val_data.ones, device=str(setup.device),
        stopped=run.stopped, history=run.history,
        checkpoint=checkpoint if best["epoch"] and checkpoint is not None else None,
        resume_file=None if checkpoint is None else resume_path(checkpoint),
        curves=run.curves, resumed_from_epoch=run.resumed_from)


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
