"""Training the feasibility MLP and its logistic-regression baseline (thesis §5.2.2).

Both minimise the binary cross-entropy of Eq. 5.1 on the same 80/20 split of a
:class:`~.dataset.Dataset`.  The split is by mission (a mission's rows share one
weather, so splitting rows would put near-copies of a validation row in the training
set), drawn from the seed.  The normalisation is the training part's mean and standard
deviation, stored in both checkpoints.

- The logistic regression is convex: full-batch L-BFGS to convergence, so the
  baseline is the best linear model of the five features, not an under-trained one.
- The MLP: Adam on shuffled mini-batches (thesis: batches of 64, learning rate 1e-4;
  the defaults of ``maneuver train feasibility`` are 256 and 1e-3, which reach the
  same accuracy in fewer epochs on a CPU), early stopping on the validation loss, the
  best epoch's weights as the checkpoint.  The epochs run on the shared trainer
  (:mod:`maneuver.plugins.learning.trainer`): every epoch writes the resume file
  (``<checkpoint stem>.resume.pt``: weights, optimiser, history, the run's options and
  the data's digest), so an interruption loses at most the epoch in progress and
  ``resume=True`` continues the same run on the same data (the shuffle of epoch ``e``
  is drawn from ``[seed, e]``).
"""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import torch

from maneuver.plugins.learning import trainer
from maneuver.plugins.learning.checkpoints import training_summary
from maneuver.plugins.learning.resume import resume_path
from maneuver.plugins.learning.torch_state import restore_training_state, training_state
from maneuver.problems.multicriteria.learning.dataset import FEATURES, Dataset
from maneuver.problems.multicriteria.learning.networks import (
    DEFAULT_DROPOUT,
    DEFAULT_HIDDEN,
    LOGREG,
    MLP,
    FeasibilityNetwork,
    build_feasibility_logreg,
    build_feasibility_mlp,
    save_feasibility_checkpoint,
)
from maneuver.progress import Progress

RESUME_FORMAT = "maneuver-feasibility-training-resume"
RESUME_VERSION = 1
#: A progress line of a pass (an epoch, the baseline's fit) goes to a log at most this often.
PROGRESS_SECONDS = 10.0


@dataclass(frozen=True)
class TrainingOptions:
    """The options of one training run (the resume file records them)."""

    hidden: tuple[int, ...] = DEFAULT_HIDDEN
    dropout: float = DEFAULT_DROPOUT
    lr: float = 1e-3
    batch_size: int = 256
    max_epochs: int = 30
    patience: int = 4
    seed: int = 0
    validation_share: float = 0.2
    max_seconds: float | None = None
    device: str = "cpu"
    logreg_iterations: int = 200


@dataclass
class ModelReport:
    """One model's outcome: losses before and after training (on the training part),
    the best validation loss and accuracy, seconds, and the checkpoint written."""

    architecture: str
    initial_train_loss: float
    train_loss: float
    validation_loss: float
    validation_accuracy: float
    seconds: float
    epochs: int
    checkpoint: Path | None
    stopped: str = "converged"
    history: list[dict[str, float]] = field(default_factory=list)
    resumed_from_epoch: int = 0


@dataclass
class FeasibilityReport:
    """Both models on one split."""

    train_rows: int
    validation_rows: int
    success_share: float
    majority_accuracy: float
    mlp: ModelReport
    logreg: ModelReport
    resume_file: Path | None

    @property
    def gap(self) -> float:
        """MLP minus logistic-regression validation accuracy (the §5.2.2 target: >= 0.05)."""
        return self.mlp.validation_accuracy - self.logreg.validation_accuracy


def split_by_mission(dataset: Dataset, share: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``(train rows, validation rows)``: ``share`` of the missions, drawn from ``seed``,
    go to validation (at least one when there are two missions or more)."""
    if not 0.0 < share < 1.0:
        raise ValueError(f"validation share must be in (0, 1), got {share!r}")
    missions = np.unique(dataset.missions)
    count = min(len(missions) - 1, max(1, round(share * len(missions)))) \
        if len(missions) > 1 else 0
    chosen = np.random.default_rng([seed, 3]).permutation(missions)[:count]
    validation = np.isin(dataset.missions, chosen)
    return np.flatnonzero(~validation), np.flatnonzero(validation)


def _tensors(dataset: Dataset, rows: np.ndarray, device: torch.device
             ) -> tuple[torch.Tensor, torch.Tensor]:
    x = torch.as_tensor(dataset.features[rows], dtype=torch.float32, device=device)
    y = torch.as_tensor(dataset.labels[rows], dtype=torch.float32, device=device)
    return x, y


def _evaluate(module: FeasibilityNetwork, x: torch.Tensor, y: torch.Tensor) -> tuple[float, float]:
    """``(mean BCE, accuracy of rounding the probability)`` in eval mode."""
    if not len(y):
        return math.nan, math.nan
    module.eval()
    with torch.no_grad():
        logits = module.logits(x)
        loss = torch.nn.functional.binary_cross_entropy_with_logits(logits, y)
        accuracy = ((logits > 0).float() == y).float().mean()
    return float(loss), float(accuracy)


def _hyperparameters(mean: np.ndarray, std: np.ndarray, **extra: Any) -> dict[str, Any]:
    return {"features": list(FEATURES), "mean": [float(v) for v in mean],
            "std": [float(v) for v in std], **extra}


def train_logistic_regression(x: torch.Tensor, y: torch.Tensor, x_val: torch.Tensor,
                              y_val: torch.Tensor, hyper: dict[str, Any], iterations: int,
                              seed: int, *, progress: bool = False,
                              stream: TextIO | None = None,
                              ) -> tuple[FeasibilityNetwork, ModelReport]:
    """Full-batch L-BFGS on Eq. 5.1 (convex: converges to the best linear model);
    ``progress``: its iterations and loss on ``stream`` (stderr)."""
    torch.manual_seed(seed)
    module = build_feasibility_logreg(**hyper).to(x.device)
    started = time.perf_counter()
    initial, _ = _evaluate(module, x, y)
    optimizer = torch.optim.LBFGS(module.parameters(), lr=1.0, max_iter=iterations,
                                  tolerance_change=1e-10, history_size=20,
                                  line_search_fn="strong_wolfe")

    bar = Progress(iterations, "logistic regression (L-BFGS evaluations)", stream=stream,
                   enabled=progress, min_interval=PROGRESS_SECONDS)
    last = [math.nan]

    def closure() -> torch.Tensor:
        optimizer.zero_grad()
        loss = torch.nn.functional.binary_cross_entropy_with_logits(module.logits(x), y)
        loss.backward()
        last[0] = float(loss.detach())
        if bar.done < iterations:  # a line search may evaluate a few times more
            bar.advance(note=f"loss {last[0]:.4f}")
        return loss

    module.train()
    optimizer.step(closure)
    if bar.done < iterations:  # converged early: the last line says where it stopped
        bar.total = bar.done
        bar.advance(0, note=f"loss {last[0]:.4f}, converged")
    bar.close()
    train_loss, _ = _evaluate(module, x, y)
    val_loss, val_accuracy = _evaluate(module, x_val, y_val)
    return module, ModelReport(architecture=LOGREG, initial_train_loss=initial,
                               train_loss=train_loss, validation_loss=val_loss,
                               validation_accuracy=val_accuracy,
                               seconds=time.perf_counter() - started, epochs=1,
                               checkpoint=None)


def logreg_path(checkpoint: str | os.PathLike[str]) -> Path:
    """The baseline's checkpoint beside the MLP's: ``model.pt`` -> ``model.logreg.pt``."""
    path = Path(checkpoint)
    return path.with_name(f"{path.stem}.logreg.pt")


def train_feasibility(dataset: Dataset, options: TrainingOptions, *,
                      checkpoint_path: str | os.PathLike[str] | None = None,
                      resume: bool = False, progress: bool = True,
                      data_summary: dict[str, Any] | None = None,
                      stream: TextIO | None = None) -> FeasibilityReport:
    """Train the baseline then the MLP on ``dataset`` (module docstring).

    ``checkpoint_path``: the MLP's best checkpoint (the baseline's at
    :func:`logreg_path`, the resume file at ``<stem>.resume.pt``).
    """
    out = stream if stream is not None else sys.stderr
    if resume and checkpoint_path is None:
        raise ValueError("resume needs checkpoint_path (the resume file lies beside it)")
    device = torch.device(options.device)
    train_rows, val_rows = split_by_mission(dataset, options.validation_share, options.seed)
    if not len(train_rows):
        raise ValueError("no training rows: the data set is empty")
    mean = dataset.features[train_rows].mean(axis=0)
    std = dataset.features[train_rows].std(axis=0)
    x, y = _tensors(dataset, train_rows, device)
    x_val, y_val = _tensors(dataset, val_rows, device)
    summary_extra = dict(data_summary or {})
    summary_extra.update(train_rows=len(train_rows), validation_rows=len(val_rows),
                         data_digest=dataset.digest(), features=list(FEATURES))
    checkpoint = None if checkpoint_path is None else Path(checkpoint_path)

    mlp_hyper = _hyperparameters(mean, std, hidden=[int(h) for h in options.hidden],
                                 dropout=float(options.dropout))
    payload = None
    if resume and checkpoint is not None:  # before the baseline: refused at once
        payload = trainer.read_resume(_driver_options(dataset, options, mlp_hyper,
                                                      checkpoint, progress, out, resume=True))
    logreg_hyper = _hyperparameters(mean, std)
    logreg, logreg_report = train_logistic_regression(
        x, y, x_val, y_val, logreg_hyper, options.logreg_iterations, options.seed,
        progress=progress, stream=out)
    if checkpoint is not None:
        logreg_report.checkpoint = save_feasibility_checkpoint(
            logreg_path(checkpoint), logreg, LOGREG, logreg_hyper, training_summary(
                instances=len(dataset), seconds=round(logreg_report.seconds, 3),
                seed=options.seed, steps=options.logreg_iterations,
                validation_loss=logreg_report.validation_loss,
                validation_accuracy=logreg_report.validation_accuracy, **summary_extra))
    if progress:
        out.write(f"logistic regression: validation accuracy "
                  f"{logreg_report.validation_accuracy:.1%} (loss "
                  f"{logreg_report.validation_loss:.4f}), {logreg_report.seconds:.1f} s\n")
        out.flush()

    mlp_report = _train_mlp(dataset, options, (x, y, x_val, y_val), mlp_hyper, checkpoint,
                            payload, progress, out, summary_extra)
    successes = float(dataset.labels[val_rows].mean()) if len(val_rows) else math.nan
    return FeasibilityReport(
        train_rows=len(train_rows), validation_rows=len(val_rows),
        success_share=float(dataset.labels.mean()),
        majority_accuracy=max(successes, 1 - successes),
        mlp=mlp_report, logreg=logreg_report,
        resume_file=None if checkpoint is None else resume_path(checkpoint))


def _mlp_config(dataset: Dataset, options: TrainingOptions,
                hyper: dict[str, Any]) -> dict[str, Any]:
    """What a resume file must have recorded to continue this MLP training."""
    return {"data": dataset.digest(), "hidden": list(hyper["hidden"]),
            "dropout": hyper["dropout"], "lr": float(options.lr),
            "batch_size": int(options.batch_size), "seed": int(options.seed),
            "validation_share": float(options.validation_share)}


class _MlpEpochs:
    """The MLP's part of the shared trainer (:mod:`maneuver.plugins.learning.trainer`):
    its mini-batches, its evaluation, its checkpoint and its share of the resume file.

    Adam on shuffled mini-batches of Eq. 5.1 (thesis §5.2.2); a batch of one row is
    skipped, batch norm needs two.
    """

    def __init__(self, dataset: Dataset, options: TrainingOptions,
                 tensors: tuple[torch.Tensor, ...], hyper: dict[str, Any],
                 checkpoint: Path | None, progress: bool, out: TextIO,
                 summary_extra: dict[str, Any]) -> None:
        self.dataset, self.options, self.hyper = dataset, options, hyper
        self.x, self.y, self.x_val, self.y_val = tensors
        self.checkpoint, self.progress, self.out = checkpoint, progress, out
        self.summary_extra = summary_extra
        torch.manual_seed(options.seed)
        self.module = build_feasibility_mlp(**hyper).to(self.x.device)
        self.optimizer = torch.optim.Adam(self.module.parameters(), lr=options.lr)
        self.initial, _ = _evaluate(self.module, self.x, self.y)

    def task(self) -> trainer.TrainingTask:
        return trainer.TrainingTask(
            train_epoch=self.train_epoch, evaluate=self.evaluate, state=self.state,
            load_state=self.load_state, epoch_line=self.epoch_line,
            keep_best=self.keep_best, save_checkpoint=self.save_checkpoint,
            interrupted_line=self.interrupted_line, shuffle=len(self.y),
            validated=bool(len(self.y_val)),
            initial_best={"loss": math.inf, "accuracy": math.nan, "epoch": 0,
                          "train_loss": math.nan})

    def train_epoch(self, epoch: int, order: np.ndarray | None,
                    clock: trainer.TrainingClock) -> trainer.Row:
        options, x, y = self.options, self.x, self.y
        self.module.train()
        rows = torch.as_tensor(order, device=x.device)
        total, seen = 0.0, 0
        bar = Progress(math.ceil(len(y) / options.batch_size),
                       f"MLP training epoch {epoch}/{options.max_epochs}", stream=self.out,
                       enabled=self.progress, min_interval=PROGRESS_SECONDS)
        for start in range(0, len(y), options.batch_size):
            index = rows[start:start + options.batch_size]
            if len(index) >= 2:  # batch norm needs two rows
                loss = torch.nn.functional.binary_cross_entropy_with_logits(
                    self.module.logits(x[index]), y[index])
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                self.optimizer.step()
                total += float(loss.detach()) * len(index)
                seen += len(index)
            bar.advance(note=f"loss {total / max(seen, 1):.4f}")
        bar.close()
        return {"epoch": epoch, "train_loss": total / len(y)}

    def evaluate(self, epoch: int) -> trainer.Row:
        loss, accuracy = _evaluate(self.module, self.x_val, self.y_val)
        return {"validation_loss": loss, "validation_accuracy": accuracy}

    def keep_best(self, epoch: int, row: trainer.Row) -> dict[str, float]:
        train_loss, _ = _evaluate(self.module, self.x, self.y)
        return {"loss": row["validation_loss"], "accuracy": row["validation_accuracy"],
                "epoch": epoch, "train_loss": train_loss}

    def save_checkpoint(self, run: trainer.TrainingRun) -> None:
        if self.checkpoint is None:
            return
        options, best = self.options, run.best
        summary = training_summary(
            instances=len(self.dataset), seconds=round(run.seconds, 3), seed=options.seed,
            epochs=run.epoch, validation_loss=best["loss"],
            validation_accuracy=best["accuracy"], lr=float(options.lr),
            batch_size=int(options.batch_size), **self.summary_extra)
        save_feasibility_checkpoint(self.checkpoint, self.module, MLP, self.hyper, summary)

    def state(self, run: trainer.TrainingRun) -> dict[str, Any]:
        return {**training_state(self.module, self.optimizer, self.x.device),
                "initial_train_loss": self.initial}

    def load_state(self, payload: dict[str, Any], run: trainer.TrainingRun) -> None:
        restore_training_state(payload, self.module, self.optimizer, self.x.device)
        self.initial = float(payload["initial_train_loss"])

    def epoch_line(self, row: trainer.Row, improved: bool, note: str,
                   run: trainer.TrainingRun) -> str:
        return (f"MLP epoch {row['epoch']}/{self.options.max_epochs}: train loss "
                f"{row['train_loss']:.4f}, validation loss {row['validation_loss']:.4f}, "
                f"accuracy {row['validation_accuracy']:.1%}{' *' if improved else ''} "
                f"({row['seconds']:.1f} s{note})")

    def interrupted_line(self, run: trainer.TrainingRun, epoch: int) -> str:
        checkpoint = self.checkpoint
        where = (f"best checkpoint {checkpoint}, resume file {resume_path(checkpoint)} "
                 f"(after epoch {len(run.history)}); rerun with --resume to continue"
                 if checkpoint is not None and run.history else "nothing saved yet")
        return f"training interrupted in epoch {epoch}: {where}"


def _train_mlp(dataset: Dataset, options: TrainingOptions,
               tensors: tuple[torch.Tensor, ...], hyper: dict[str, Any],
               checkpoint: Path | None, payload: dict[str, Any] | None, progress: bool,
               out: TextIO, summary_extra: dict[str, Any]) -> ModelReport:
    """The MLP's epochs on the shared trainer, with early stopping, checkpoint and
    resume file (``payload``: the resume file's content, read and checked by the
    caller)."""
    epochs = _MlpEpochs(dataset, options, tensors, hyper, checkpoint, progress, out,
                        summary_extra)
    run = trainer.run_training(epochs.task(),
                               _driver_options(dataset, options, hyper, checkpoint, progress,
                                               out, payload is not None),
                               payload)
    best = run.best
    return ModelReport(architecture=MLP, initial_train_loss=epochs.initial,
                       train_loss=float(best["train_loss"]),
                       validation_loss=float(best["loss"]),
                       validation_accuracy=float(best["accuracy"]), seconds=run.seconds,
                       epochs=len(run.history),
                       checkpoint=checkpoint if best["epoch"] else None,
                       stopped=run.stopped, history=run.history,
                       resumed_from_epoch=run.resumed_from)


def _driver_options(dataset: Dataset, options: TrainingOptions, hyper: dict[str, Any],
                    checkpoint: Path | None, progress: bool, out: TextIO,
                    resume: bool) -> trainer.DriverOptions:
    """How the shared trainer runs the MLP: best epoch kept, no curves PNG."""
    return trainer.DriverOptions(
        max_epochs=options.max_epochs, patience=options.patience,
        max_seconds=options.max_seconds, seed=options.seed, checkpoint=checkpoint,
        resume=resume, resume_format=_resume_format(dataset, options, hyper),
        curves=False, progress=progress, stream=out)


def _resume_format(dataset: Dataset, options: TrainingOptions,
                   hyper: dict[str, Any]) -> trainer.ResumeFormat:
    return trainer.ResumeFormat(RESUME_FORMAT, RESUME_VERSION,
                                _mlp_config(dataset, options, hyper),
                                what="feasibility training resume file")
