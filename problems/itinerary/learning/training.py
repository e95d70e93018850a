"""The training loop of the itinerary GCNs (thesis §3.2.3.3, §3.3.2.1, §3.3.5, §4.2).

:func:`train_model` fits a network of :mod:`.networks` to an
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
  them, and :func:`~.networks.first_node_preferences` takes its softmax over them
  too), so the network is not trained to rule out impossible nodes;
- ``"value"`` (§4.2, Eq. 4.1): mean squared error on the optimal cost divided by a
  normaliser, so that targets are about 1 whatever the graph's unit: per graph the
  largest training target (stored in the checkpoint's training summary, and folded
  into the output layer when the checkpoint is written, so the saved network
  predicts costs as :func:`~.networks.predict_values` expects); for the agnostic
  model the per-example scale of the agnostic encoding
  (:func:`~.encoding.agnostic_scale_batch`), which ``predict_values`` multiplies back.

Examples with fewer than two allowed choices (one mandatory node left; a current
node with one neighbour) are left out of training and of the accuracy: their loss is
exactly 0 and the recursive order takes them without the network, so counting them
would only inflate the accuracy.  The report says how many were left out.  The
batches, losses and evaluation passes are those of :mod:`.example_batches`.

Accuracy is ``argmax`` over the masked logits equal to the label.  The epochs run on
the shared trainer (:mod:`maneuver.plugins.learning.trainer`).  The best network
by validation loss is written atomically with :func:`~.networks.save_itinerary_checkpoint`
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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import torch

from maneuver.errors import InputError
from maneuver.plugins.learning import trainer
from maneuver.plugins.learning.arguments import require_one_of
from maneuver.plugins.learning.checkpoints import training_summary
from maneuver.plugins.learning.devices import resolve_device
from maneuver.plugins.learning.resume import curves_path, resume_path
from maneuver.plugins.learning.torch_state import (
    restore_training_state,
    training_state,
    weights_copy,
)
from maneuver.problems.itinerary.learning.example_batches import (
    PROGRESS_SECONDS,
    EncodedBatch,
    Parts,
    TrainingExamples,
    accuracy_by_size,
    batch_inputs,
    encode_states,
    evaluate_examples,
    example_loss,
    running_note,
    select_examples,
)
from maneuver.problems.itinerary.learning.examples import ExampleSet
from maneuver.problems.itinerary.learning.networks import (
    AGNOSTIC,
    ARCHITECTURES,
    PER_GRAPH,
    build_itinerary_gcn,
    default_hyperparameters,
    save_itinerary_checkpoint,
)
from maneuver.problems.itinerary.model import Graph

__all__ = ["HEADS", "RESUME_FORMAT", "EncodedBatch", "TrainingReport", "curves_path",
           "encode_states", "fold_value_scale", "resume_path", "train_model",
           "write_training_curves"]

HEADS = ("next", "first", "value")
#: The checkpoint's ``training.target`` of each head.
TARGETS = {"next": "next_mandatory", "first": "first_step", "value": "value"}
RESUME_FORMAT = "maneuver-itinerary-training-resume"
RESUME_VERSION = 1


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

def fold_value_scale(module: torch.nn.Module, scale: float) -> dict[str, torch.Tensor]:
    """The state dict of a per-graph value network trained on ``cost / scale`` with its
    output layer multiplied by ``scale``: the saved network predicts costs."""
    state = weights_copy(module)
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
    ``seed``).  ``hyperparameters`` override :func:`~.networks.default_hyperparameters`
    (width 100, depth 3, dropout 0.1, batch norm).  Adam with learning rate ``lr``;
    stops after ``max_epochs`` epochs or ``patience`` epochs without a lower validation
    loss.  ``checkpoint_path``: the best network is written there (and the resume file
    and curves beside it); ``resume=True`` continues from the resume file.
    ``data_summary`` joins the checkpoint's training metadata (how the data was made).
    ``max_seconds``: no new epoch starts once the training seconds (resumed runs
    included) reach it (``stopped = "time_limit"``).  ``on_epoch(row)`` is called
    after each epoch's files are written.
    """
    _check_options(architecture, head, batch_size, max_epochs, patience, lr, resume,
                   checkpoint_path)
    torch_device = resolve_device(device)
    parts, val_parts = _split(data, validation, graph, architecture, seed)
    train_data, val_data = select_examples(head, parts), select_examples(head, val_parts)
    if not len(train_data):
        raise InputError(f"no training example with two choices or more for head {head!r}",
                         field="examples")
    setup = _Setup(
        architecture=architecture, head=head,
        hyper=default_hyperparameters(architecture, parts[0][0],
                                      head="value" if head == "value" else "node",
                                      **(hyperparameters or {})),
        lr=lr, batch_size=batch_size, max_epochs=max_epochs, seed=seed,
        device=torch_device,
        checkpoint=None if checkpoint_path is None else Path(checkpoint_path),
        fingerprint=parts[0][0].fingerprint() if architecture == PER_GRAPH else None,
        graphs=sorted(g.fingerprint() for g, _ in parts), progress=progress,
        stream=stream if stream is not None else sys.stderr,
        summary=dict(data_summary or {}))
    epochs = _GcnEpochs(train_data, val_data, setup)
    run = trainer.run_training(epochs.task(), trainer.DriverOptions(
        max_epochs=max_epochs, patience=patience, max_seconds=max_seconds, seed=seed,
        checkpoint=setup.checkpoint, resume=resume,
        resume_format=trainer.ResumeFormat(RESUME_FORMAT, RESUME_VERSION, epochs.config),
        curves=curves, progress=progress, stream=setup.stream, on_epoch=on_epoch))
    return _report(epochs, run)


def _check_options(architecture: str, head: str, batch_size: int, max_epochs: int,
                   patience: int, lr: float, resume: bool,
                   checkpoint_path: str | os.PathLike[str] | None) -> None:
    require_one_of("architecture", architecture, ARCHITECTURES)
    require_one_of("head", head, HEADS)
    if batch_size < 1 or max_epochs < 1 or patience < 1:
        raise ValueError("batch_size, max_epochs and patience must be >= 1")
    if not (lr >= 0 and math.isfinite(lr)):
        raise ValueError(f"lr must be a finite number >= 0, got {lr!r}")
    if resume and checkpoint_path is None:
        raise ValueError("resume needs checkpoint_path (the resume file lies beside it)")


def _split(data: ExampleSet | Parts, validation: ExampleSet | Parts | None,
           graph: Graph | None, architecture: str, seed: int
           ) -> tuple[list[tuple[Graph, ExampleSet]], list[tuple[Graph, ExampleSet]]]:
    """The training and validation parts: ``validation`` or an 80/20 split of each
    graph's examples by root instance; a per-graph model refuses a second graph."""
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
    return parts, val_parts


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


@dataclass(frozen=True)
class _Setup:
    """The options of one GCN run, as :func:`train_model` checked them."""

    architecture: str
    head: str
    hyper: dict[str, Any]
    lr: float
    batch_size: int
    max_epochs: int
    seed: int
    device: torch.device
    checkpoint: Path | None
    fingerprint: str | None
    graphs: list[str]
    progress: bool
    stream: TextIO
    summary: dict[str, Any]


class _GcnEpochs:
    """The GCN's part of the shared trainer (:mod:`maneuver.plugins.learning.trainer`):
    Adam on mini-batches of the head's loss, the validation pass, the best network's
    weights and its checkpoint (the value normaliser folded into it)."""

    def __init__(self, train_data: TrainingExamples, val_data: TrainingExamples,
                 setup: _Setup) -> None:
        self.train_data, self.val_data, self.setup = train_data, val_data, setup
        self.value_scale = None
        if setup.head == "value" and setup.architecture == PER_GRAPH:
            values = np.concatenate([s.value[train_data.row[train_data.owner == g]]
                                     for g, s in enumerate(train_data.sets)])
            self.value_scale = float(max(values.max(), 1e-12))
        self.config = {"architecture": setup.architecture, "head": setup.head,
                       "hyperparameters": dict(setup.hyper), "lr": float(setup.lr),
                       "batch_size": int(setup.batch_size), "seed": int(setup.seed),
                       "train_examples": len(train_data),
                       "validation_examples": len(val_data), "graphs": setup.graphs}
        torch.manual_seed(setup.seed)
        self.module = build_itinerary_gcn(**setup.hyper).to(setup.device)
        self.optimizer = torch.optim.Adam(self.module.parameters(), lr=setup.lr)
        self.steps = 0
        self.best_state: dict[str, torch.Tensor] | None = None

    def task(self) -> trainer.TrainingTask:
        return trainer.TrainingTask(
            train_epoch=self.train_epoch, evaluate=self.evaluate, state=self.state,
            load_state=self.load_state, epoch_line=self.epoch_line,
            keep_best=self.keep_best, save_checkpoint=self.save_checkpoint,
            write_curves=lambda history, path: write_training_curves(history, path,
                                                                     self.setup.head),
            shuffle=len(self.train_data), validated=bool(len(self.val_data)),
            initial_best={"loss": math.inf, "accuracy": math.nan, "epoch": 0})

    def train_epoch(self, epoch: int, order: np.ndarray | None,
                    clock: trainer.TrainingClock) -> trainer.Row:
        from maneuver.progress import Progress

        setup, data = self.setup, self.train_data
        self.module.train()
        total, right, seen = 0.0, 0, 0
        # a log gets a line every PROGRESS_SECONDS at most (and the last one)
        bar = Progress(math.ceil(len(data) / setup.batch_size),
                       f"training epoch {epoch}/{setup.max_epochs}", stream=setup.stream,
                       enabled=setup.progress, min_interval=PROGRESS_SECONDS)
        with bar:
            for start in range(0, len(data), setup.batch_size):
                index = order[start:start + setup.batch_size]
                batch, allowed, labels = batch_inputs(data, index, setup.architecture,
                                                      setup.head, setup.device)
                loss, correct = example_loss(self.module, batch, allowed, labels, setup.head,
                                             self.value_scale, setup.device)
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                self.optimizer.step()
                self.steps += 1
                total += float(loss.detach()) * index.size
                seen += index.size
                if correct is not None:
                    right += int(correct.sum())
                bar.advance(note=running_note(total, right, seen, setup.head))
        return {"epoch": epoch, "train_loss": total / len(data),
                "train_accuracy": math.nan if setup.head == "value" else right / len(data),
                "steps": self.steps}

    def evaluate(self, epoch: int) -> trainer.Row:
        setup = self.setup
        loss, accuracy = evaluate_examples(
            self.module, self.val_data, setup.architecture, setup.head, self.value_scale,
            setup.device, label=(f"validation epoch {epoch}/{setup.max_epochs}"
                                 if setup.progress else None), stream=setup.stream)
        return {"validation_loss": loss, "validation_accuracy": accuracy}

    def keep_best(self, epoch: int, row: trainer.Row) -> dict[str, float]:
        self.best_state = weights_copy(self.module)
        return {"loss": row["validation_loss"], "accuracy": row["validation_accuracy"],
                "epoch": epoch}

    def save_checkpoint(self, run: trainer.TrainingRun) -> None:
        setup, best = self.setup, run.best
        if setup.checkpoint is None:
            return
        state = (fold_value_scale(self.module, self.value_scale)
                 if self.value_scale is not None else self.module.state_dict())
        summary = training_summary(
            instances=len(self.train_data) + len(self.val_data),
            seconds=round(run.seconds, 3), seed=setup.seed, epochs=run.epoch,
            steps=self.steps, target=TARGETS[setup.head],
            train_examples=len(self.train_data), validation_examples=len(self.val_data),
            validation_loss=best["loss"],
            validation_accuracy=None if math.isnan(best["accuracy"]) else best["accuracy"],
            lr=float(setup.lr), batch_size=int(setup.batch_size),
            device=str(setup.device), value_scale=self.value_scale, **setup.summary)
        save_itinerary_checkpoint(setup.checkpoint, state, setup.hyper, setup.architecture,
                                  setup.fingerprint, summary)

    def state(self, run: trainer.TrainingRun) -> dict[str, Any]:
        return {**training_state(self.module, self.optimizer, self.setup.device),
                "steps": self.steps, "value_scale": self.value_scale,
                "best_model": self.best_state}

    def load_state(self, payload: dict[str, Any], run: trainer.TrainingRun) -> None:
        restore_training_state(payload, self.module, self.optimizer, self.setup.device)
        self.steps = int(payload["steps"])
        self.best_state = payload.get("best_model")
        if self.value_scale is not None:
            self.value_scale = float(payload["value_scale"])

    def epoch_line(self, row: trainer.Row, improved: bool, note: str,
                   run: trainer.TrainingRun) -> str:
        return _epoch_line(row, self.setup.head, improved) + note


def _report(epochs: _GcnEpochs, run: trainer.TrainingRun) -> TrainingReport:
    """The report of a run, with the best network's validation accuracy by ``|M|``."""
    setup, train_data, val_data = epochs.setup, epochs.train_data, epochs.val_data
    by_size: dict[int, tuple[int, float]] = {}
    if setup.head != "value" and epochs.best_state is not None and len(val_data):
        evaluator = build_itinerary_gcn(**setup.hyper).to(setup.device)
        evaluator.load_state_dict(epochs.best_state)
        by_size = accuracy_by_size(evaluator, val_data, setup.architecture, setup.head,
                                   setup.device,
                                   label="evaluation by |M|" if setup.progress else None,
                                   stream=setup.stream)
    best, checkpoint = run.best, setup.checkpoint
    return TrainingReport(
        architecture=setup.architecture, head=setup.head, hyperparameters=setup.hyper,
        best_validation_loss=float(best["loss"]),
        best_validation_accuracy=float(best["accuracy"]), best_epoch=int(best["epoch"]),
        epochs=len(run.history), steps=epochs.steps, seconds=run.seconds,
        train_examples=len(train_data), validation_examples=len(val_data),
        dropped_examples=train_data.dropped + val_data.dropped, device=str(setup.device),
        stopped=run.stopped, history=run.history,
        checkpoint=checkpoint if best["epoch"] else None,
        resume_file=None if checkpoint is None else resume_path(checkpoint),
        curves=run.curves, resumed_from_epoch=run.resumed_from,
        value_scale=epochs.value_scale, validation_accuracy_by_size=by_size)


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
