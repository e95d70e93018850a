"""The epoch driver every trainer runs on: one loop around the problem's own batches.

Why one driver: the feasibility MLP (thesis §5.2.2), the DTNU MPNN (§6.2.4.1, §6.2.6),
the itinerary GCN (§3.3.5, §4.2) and its policy gradient (§4.3.2, Algorithm 3) share
the same skeleton around their batches: count the epochs, stop at a time budget,
shuffle each epoch from the seed, say a line per epoch, stop early after ``patience``
epochs without a lower validation loss, keep the best network, write a resume file
so that an interruption loses at most the epoch in progress, and draw the curves.
Written once, these behave alike in every trainer, and a new trainer gets them by
describing only what it alone knows in a :class:`TrainingTask`: how to train one
epoch, how to evaluate, what its state is, how to write its checkpoint and its lines.

The driver owns:

- the epoch count (``max_epochs``; ``None``: until the time budget), and the time
  budget ``max_seconds`` of training seconds, resumed runs included, checked before
  each epoch (a task may check it inside an epoch through :class:`TrainingClock`);
- the shuffle of epoch ``e``: ``numpy.random.default_rng([seed, e]).permutation(n)``,
  so a resumed run draws the same orders without any saved numpy state;
- early stopping and the best epoch (``keep="best"``): after every epoch the resume
  file; the checkpoint whenever the validation loss is the lowest so far; the curves
  at the end.  Ctrl-C leaves the files of the last finished epoch and says where
  they are;
- the latest state (``keep="latest"``, for a run without validation such as the
  policy gradient, whose "epochs" are instances): every ``save_every`` epochs, at the
  end and on Ctrl-C, the checkpoint, the resume file and the curves of the run as it
  stands (the task's state says how to save a run cut inside an epoch);
- the resume file, ``<checkpoint stem>.resume.pt``: the loop's keys (``epoch``,
  ``history``, ``best``, ``bad_epochs``, ``seconds``, ``stopped``: :data:`LOOP_KEYS`)
  beside the task's own, written and read with :mod:`maneuver.plugins.learning.resume`,
  so a resumed run continues the run it continues and no other.

This module imports numpy; torch is the task's business.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TextIO

import numpy as np

from maneuver.plugins.learning.arguments import require_one_of
from maneuver.plugins.learning.resume import (
    curves_path,
    load_resume,
    resume_path,
    save_resume,
)
from maneuver.progress import clock

__all__ = ["LOOP_KEYS", "DriverOptions", "ResumeFormat", "Row", "TrainingClock", "TrainingRun",
           "TrainingTask", "read_resume", "run_training", "shuffled_order"]

#: One epoch's figures, as the history keeps them.
Row = dict[str, Any]
KEEPS = ("best", "latest")
#: The loop's keys of a resume file (:class:`TrainingRun`'s saved fields).
LOOP_KEYS = ("epoch", "history", "best", "bad_epochs", "seconds", "stopped")


def _no_best() -> dict[str, float]:
    return {"loss": math.inf, "epoch": 0}


@dataclass
class TrainingRun:
    """Where a run stands (the loop's part of the resume file).

    ``epoch``: finished epochs; ``history``: one row per finished epoch; ``best``:
    what the task kept of the best epoch (``loss`` and ``epoch`` at least, epoch 0
    when none was kept); ``bad_epochs``: epochs since the best; ``seconds``: training
    seconds, resumed runs included; ``stopped``: why the run ended (the limit's name,
    ``early_stopping``, ``time_limit`` or ``already_done``); ``resumed_from``: the
    epochs finished before this call; ``curves``: the PNG written, if any.
    """

    epoch: int = 0
    history: list[Row] = field(default_factory=list)
    best: dict[str, float] = field(default_factory=_no_best)
    bad_epochs: int = 0
    seconds: float = 0.0
    stopped: str = "max_epochs"
    resumed_from: int = 0
    curves: Path | None = None


class TrainingClock:
    """The run's training seconds against its budget; the epoch in progress counts.

    Why a task sees it: an epoch of the policy gradient may last longer than the
    budget (thousands of gradient steps), so it checks :meth:`exhausted` between steps
    and hands its epoch back unfinished.
    """

    def __init__(self, run: TrainingRun, limit: float | None) -> None:
        self.run, self.limit = run, limit
        self._started: float | None = None

    def spent(self) -> float:
        """Training seconds so far, the epoch in progress included."""
        running = 0.0 if self._started is None else time.perf_counter() - self._started
        return self.run.seconds + running

    def exhausted(self) -> bool:
        """Whether the budget is spent (never without a budget)."""
        return self.limit is not None and self.spent() >= self.limit

    def start(self) -> None:
        self._started = time.perf_counter()

    def stop(self) -> float:
        """End the epoch in progress: its seconds join the run's and are returned."""
        if self._started is None:
            return 0.0
        seconds = time.perf_counter() - self._started
        self._started = None
        self.run.seconds += seconds
        return seconds


@dataclass
class TrainingTask:
    """What a problem gives the driver: plain callables, so that a trainer is a few
    methods of its own class and never a subclass of the driver.

    - ``train_epoch(epoch, order, clock)``: one epoch over the batches in ``order``
      (the seeded shuffle, ``None`` without ``shuffle``); returns the epoch's row, or
      ``None`` when ``clock`` ran out inside the epoch (the run stops, the task keeps
      what it did in its state);
    - ``evaluate(epoch)``: validation figures joined to the row; ``keep="best"``
      reads ``validation_loss``;
    - ``state(run)`` / ``load_state(payload, run)``: the task's keys of the resume
      file (weights, optimiser, torch RNG...), and their reading back;
    - ``epoch_line(row, improved, note, run)``: the progress line of an epoch
      (``note``: the driver's ", ~MM:SS left at most", empty after the last epoch);
    - ``keep_best(epoch, row)``: what ``run.best`` keeps of an epoch with the lowest
      validation loss so far (it may also copy the weights); by default its loss and
      number;
    - ``save_checkpoint(run)``: write the checkpoint (the best epoch's, or the
      latest state's with ``keep="latest"``);
    - ``write_curves(history, path)``: the curves PNG, ``None`` without matplotlib;
    - ``interrupted_line(run, epoch)``: what Ctrl-C says (by default where the best
      checkpoint and the resume file are);
    - ``shuffle``: how many items each epoch shuffles (``None``: no shuffle);
    - ``validated``: whether there is validation data (without it, the first epoch
      is the best one);
    - ``initial_best``: ``run.best`` before any epoch.
    """

    train_epoch: Callable[[int, np.ndarray | None, TrainingClock], Row | None]
    state: Callable[[TrainingRun], dict[str, Any]]
    load_state: Callable[[dict[str, Any], TrainingRun], None]
    epoch_line: Callable[[Row, bool, str, TrainingRun], str]
    evaluate: Callable[[int], Row] | None = None
    keep_best: Callable[[int, Row], dict[str, float]] | None = None
    save_checkpoint: Callable[[TrainingRun], None] | None = None
    write_curves: Callable[[list[Row], Path], Path | None] | None = None
    interrupted_line: Callable[[TrainingRun, int], str] | None = None
    shuffle: int | None = None
    validated: bool = True
    initial_best: dict[str, float] = field(default_factory=_no_best)


@dataclass(frozen=True)
class ResumeFormat:
    """The name, version and run options a resume file records: a file of another
    format, version or run is refused (:func:`~.resume.load_resume`)."""

    name: str
    version: int
    config: dict[str, Any]
    what: str = "training resume file"


@dataclass(frozen=True)
class DriverOptions:
    """How the driver runs a task (module docstring).  ``checkpoint``: the
    checkpoint's path (the resume file and curves beside it; ``None`` writes
    nothing); ``limit_reason``: ``run.stopped`` when ``max_epochs`` ends the run;
    ``done_reason``: when a resumed run had nothing left to do (``None``: the
    limit's name); ``on_epoch(row)``: after each epoch's files and line;
    ``loop_keys``: the loop's keys the resume file holds (a format that keeps its
    counters in its own layout names fewer, and its ``load_state`` sets them)."""

    max_epochs: int | None
    resume_format: ResumeFormat
    patience: int | None = None
    max_seconds: float | None = None
    seed: int = 0
    checkpoint: Path | None = None
    resume: bool = False
    keep: Literal["best", "latest"] = "best"
    save_every: int = 1
    curves: bool = True
    progress: bool = True
    stream: TextIO | None = None
    on_epoch: Callable[[Row], None] | None = None
    limit_reason: str = "max_epochs"
    done_reason: str | None = "already_done"
    loop_keys: tuple[str, ...] = LOOP_KEYS

    def __post_init__(self) -> None:
        require_one_of("keep", self.keep, KEEPS)
        if self.save_every < 1:
            raise ValueError(f"save_every must be >= 1, got {self.save_every!r}")
        if self.resume and self.checkpoint is None:
            raise ValueError("resume needs checkpoint_path (the resume file lies beside it)")
        unknown = sorted(set(self.loop_keys) - set(LOOP_KEYS))
        if unknown:
            raise ValueError(f"unknown loop keys {unknown}; known: {list(LOOP_KEYS)}")


def shuffled_order(seed: int, epoch: int, count: int) -> np.ndarray:
    """The order of epoch ``epoch``'s items: a permutation drawn from ``[seed, epoch]``
    alone, so that epoch ``e`` of a resumed run is epoch ``e`` of the straight run."""
    return np.random.default_rng([seed, epoch]).permutation(count)


def read_resume(options: DriverOptions) -> dict[str, Any]:
    """The resume file of ``options.checkpoint``, checked against the run's format,
    version and options.  A trainer may call it before any other work, so that a
    wrong ``--resume`` is refused at once, then hand the payload to :func:`run_training`."""
    if options.checkpoint is None:
        raise ValueError("resume needs checkpoint_path (the resume file lies beside it)")
    form = options.resume_format
    return load_resume(resume_path(options.checkpoint), format_name=form.name,
                       version=form.version, config=form.config, what=form.what)


def run_training(task: TrainingTask, options: DriverOptions,
                 payload: dict[str, Any] | None = None) -> TrainingRun:
    """Run ``task`` under ``options`` (module docstring) and return where it ended.

    ``payload``: the resume file already read by :func:`read_resume` (with
    ``options.resume``; read here otherwise).  A ``KeyboardInterrupt`` says what was
    kept, then propagates.
    """
    return _Driver(task, options).run(payload)


class _Driver:
    """One run of the loop; its methods share the run's state."""

    def __init__(self, task: TrainingTask, options: DriverOptions) -> None:
        self.task, self.options = task, options
        self.stream = options.stream if options.stream is not None else sys.stderr
        self.state = TrainingRun(best=dict(task.initial_best), stopped=options.limit_reason)
        self.clock = TrainingClock(self.state, options.max_seconds)
        self.finished = False

    def run(self, payload: dict[str, Any] | None) -> TrainingRun:
        run = self.state
        if self.options.resume:
            self._restore(payload if payload is not None else read_resume(self.options))
        epoch = run.epoch
        try:
            while self._more():
                if self.clock.exhausted():
                    run.stopped = "time_limit"
                    break
                epoch = run.epoch + 1
                row = self._epoch(epoch)
                if row is None:
                    run.stopped = "time_limit"
                    break
                self._after(epoch, row)
        except KeyboardInterrupt:
            self._interrupted(epoch)
            raise
        self._close()
        return run

    def _more(self) -> bool:
        limit = self.options.max_epochs
        return not self.finished and (limit is None or self.state.epoch < limit)

    def _restore(self, payload: dict[str, Any]) -> None:
        """The loop's keys of ``payload`` (a task may keep some in its own layout:
        its ``load_state`` runs after and may set them), then the task's."""
        run, options = self.state, self.options
        run.history = [dict(row) for row in payload.get("history", [])]
        run.epoch = int(payload.get("epoch", len(run.history)))
        run.best = dict(payload.get("best", run.best))
        run.bad_epochs = int(payload.get("bad_epochs", 0))
        run.seconds = float(payload.get("seconds", 0.0))
        self.task.load_state(payload, run)
        run.resumed_from = run.epoch
        early = payload.get("stopped") == "early_stopping"
        self.finished = early or (options.max_epochs is not None
                                  and run.epoch >= options.max_epochs)
        if early:
            run.stopped = "early_stopping"
        elif self.finished and options.done_reason is not None:
            run.stopped = options.done_reason

    def _epoch(self, epoch: int) -> Row | None:
        """Train (and evaluate) epoch ``epoch``; its row, ``None`` when cut by time."""
        task = self.task
        self.clock.start()
        order = (None if task.shuffle is None
                 else shuffled_order(self.options.seed, epoch, task.shuffle))
        row = task.train_epoch(epoch, order, self.clock)
        if row is not None and task.evaluate is not None:
            row = {**row, **task.evaluate(epoch)}
        seconds = self.clock.stop()
        if row is not None:
            row.setdefault("seconds", seconds)
        return row

    def _after(self, epoch: int, row: Row) -> None:
        """A finished epoch: its row, the best, the files, its line, the callback."""
        run, options = self.state, self.options
        run.history.append(row)
        run.epoch = epoch
        improved = False
        if options.keep == "best":
            improved = self._judge(epoch, row)
            self._save_resume()
        elif (epoch - run.resumed_from) % options.save_every == 0:
            self._save_latest()
        if options.progress:
            self.stream.write(self.task.epoch_line(row, improved, self._time_left(), run)
                              + "\n")
            self.stream.flush()
        if options.on_epoch is not None:
            options.on_epoch(row)

    def _judge(self, epoch: int, row: Row) -> bool:
        """Keep the epoch if its validation loss is the lowest so far; early stopping."""
        run, task, options = self.state, self.task, self.options
        loss = row["validation_loss"]
        improved = loss < run.best["loss"] or (epoch == 1 and not task.validated)
        if improved:
            run.best = (task.keep_best(epoch, row) if task.keep_best is not None
                        else {"loss": loss, "epoch": epoch})
            run.bad_epochs = 0
            if task.save_checkpoint is not None and options.checkpoint is not None:
                task.save_checkpoint(run)
        else:
            run.bad_epochs += 1
        if options.patience is not None and run.bad_epochs >= options.patience:
            run.stopped, self.finished = "early_stopping", True
        return improved

    def _time_left(self) -> str:
        """``", ~MM:SS left at most"`` after an epoch (none after the last): the
        epochs left at the mean pace so far, or the budget left if shorter."""
        run, options = self.state, self.options
        if self.finished or options.max_epochs is None or run.epoch >= options.max_epochs:
            return ""
        left = run.seconds / run.epoch * (options.max_epochs - run.epoch)
        if options.max_seconds is not None:
            left = min(left, max(0.0, options.max_seconds - run.seconds))
        return f", ~{clock(left)} left at most"

    def _save_resume(self) -> None:
        if self.options.checkpoint is None:
            return
        run, form = self.state, self.options.resume_format
        loop = {"epoch": run.epoch, "history": run.history, "best": run.best,
                "bad_epochs": run.bad_epochs, "seconds": run.seconds, "stopped": run.stopped}
        save_resume({"format": form.name, "version": form.version, "config": form.config,
                     **{key: loop[key] for key in self.options.loop_keys},
                     **self.task.state(run)}, resume_path(self.options.checkpoint))

    def _save_latest(self) -> None:
        """The checkpoint, the resume file and the curves of the run as it stands."""
        checkpoint = self.options.checkpoint
        if checkpoint is None:
            return
        if self.task.save_checkpoint is not None:
            self.task.save_checkpoint(self.state)
        self._save_resume()
        self._write_curves()

    def _write_curves(self) -> None:
        run, checkpoint = self.state, self.options.checkpoint
        if (self.options.curves and checkpoint is not None and run.history
                and self.task.write_curves is not None):
            run.curves = self.task.write_curves(run.history, curves_path(checkpoint))

    def _close(self) -> None:
        if self.options.keep == "latest":
            self._save_latest()
        else:
            self._write_curves()

    def _interrupted(self, epoch: int) -> None:
        """Ctrl-C in ``epoch``: with ``keep="latest"`` save the run as it stands (the
        best epoch's files are already written), then say what was kept."""
        if self.options.keep == "latest":
            self.clock.stop()
            self._save_latest()
        line = (self.task.interrupted_line(self.state, epoch)
                if self.task.interrupted_line is not None
                else self._interrupted_line(epoch))
        self.stream.write(line + "\n")
        self.stream.flush()

    def _interrupted_line(self, epoch: int) -> str:
        run, checkpoint = self.state, self.options.checkpoint
        done = len(run.history)
        where = (f"best checkpoint {checkpoint} (epoch {int(run.best['epoch'])}), resume "
                 f"file {resume_path(checkpoint)} (after epoch {done}); rerun with "
                 "--resume to continue" if checkpoint is not None and done
                 else "nothing saved yet")
        return f"training interrupted in epoch {epoch}: {where}"
