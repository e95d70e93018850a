"""The shared epoch driver (``maneuver.plugins.learning.trainer``) on a tiny regression
network: the time budget, early stopping, the best checkpoint, exact resume, Ctrl-C
keeping the last finished epoch, the latest-state mode, and the shared CLI options."""

from __future__ import annotations

import argparse
import io

import numpy as np
import pytest

from maneuver.testing import needs_extra

torch = needs_extra("torch", "learn")

from maneuver.errors import InputError  # noqa: E402
from maneuver.plugins.learning import trainer  # noqa: E402
from maneuver.plugins.learning.resume import curves_path, resume_path  # noqa: E402
from maneuver.plugins.learning.trainer import (  # noqa: E402
    DriverOptions,
    ResumeFormat,
    TrainingTask,
    run_training,
    shuffled_order,
)
from maneuver.plugins.learning.trainer_options import add_training_options  # noqa: E402

pytestmark = pytest.mark.usefixtures("one_torch_thread")

ROWS, BATCH = 32, 8


class Regression:
    """``y = 2x + 1`` fit by a network with dropout (so the torch RNG matters) on
    shuffled mini-batches; ``losses`` scripts the validation losses, ``stop_in`` raises
    KeyboardInterrupt inside that epoch's training."""

    def __init__(self, losses=None, stop_in=None):
        data = np.random.default_rng(7)
        x = data.normal(size=(ROWS, 1)).astype(np.float32)
        self.x = torch.from_numpy(x)
        self.y = torch.from_numpy(2 * x + 1 + 0.1 * data.normal(size=(ROWS, 1)).astype(
            np.float32))
        torch.manual_seed(0)
        self.module = torch.nn.Sequential(torch.nn.Linear(1, 8), torch.nn.ReLU(),
                                          torch.nn.Dropout(0.2), torch.nn.Linear(8, 1))
        self.optimizer = torch.optim.SGD(self.module.parameters(), lr=0.05)
        self.losses, self.stop_in = losses, stop_in
        self.orders, self.checkpoints = [], []

    def train_epoch(self, epoch, order, clock):
        if epoch == self.stop_in:
            raise KeyboardInterrupt
        self.orders.append(order.copy())
        self.module.train()
        total = 0.0
        for start in range(0, ROWS, BATCH):
            index = torch.from_numpy(order[start:start + BATCH])
            loss = torch.nn.functional.mse_loss(self.module(self.x[index]), self.y[index])
            self.optimizer.zero_grad()
            loss.backward()
            self.optimizer.step()
            total += float(loss.detach())
        return {"epoch": epoch, "train_loss": total / (ROWS // BATCH)}

    def evaluate(self, epoch):
        if self.losses is not None:
            return {"validation_loss": self.losses[epoch - 1]}
        self.module.eval()
        with torch.no_grad():
            loss = torch.nn.functional.mse_loss(self.module(self.x), self.y)
        return {"validation_loss": float(loss)}

    def state(self, run):
        return {"model": self.module.state_dict(), "optimizer": self.optimizer.state_dict(),
                "torch_rng": torch.get_rng_state()}

    def load_state(self, payload, run):
        self.module.load_state_dict(payload["model"])
        self.optimizer.load_state_dict(payload["optimizer"])
        torch.set_rng_state(payload["torch_rng"])

    def save_checkpoint(self, run):
        weights = {k: v.detach().clone() for k, v in self.module.state_dict().items()}
        self.checkpoints.append((run.epoch, weights))

    def task(self, **overrides):
        values = {"train_epoch": self.train_epoch, "evaluate": self.evaluate,
                  "state": self.state, "load_state": self.load_state,
                  "epoch_line": lambda row, improved, note, run:
                      f"epoch {row['epoch']}{' *' if improved else ''}{note}",
                  "save_checkpoint": self.save_checkpoint,
                  "write_curves": write_curves, "shuffle": ROWS}
        values.update(overrides)
        return TrainingTask(**values)


def write_curves(history, path):
    """A stand-in for a PNG: the number of epochs drawn."""
    path.write_text(str(len(history)))
    return path


FORMAT = ResumeFormat("maneuver-test-training-resume", 1, {"lr": 0.05})


def options(tmp_path=None, name="m.pt", **overrides):
    values = {"max_epochs": 4, "resume_format": FORMAT, "patience": 10,
              "checkpoint": None if tmp_path is None else tmp_path / name,
              "progress": False, "stream": io.StringIO()}
    values.update(overrides)
    return DriverOptions(**values)


def weights(module):
    return {k: v.detach().clone() for k, v in module.state_dict().items()}


def test_each_epoch_is_shuffled_from_the_seed_and_the_epoch_alone(tmp_path):
    model = Regression()
    run = run_training(model.task(), options(tmp_path, seed=5, max_epochs=3))
    assert run.epoch == 3 and [row["epoch"] for row in run.history] == [1, 2, 3]
    for epoch, order in enumerate(model.orders, 1):
        np.testing.assert_array_equal(order, shuffled_order(5, epoch, ROWS))
        np.testing.assert_array_equal(
            order, np.random.default_rng([5, epoch]).permutation(ROWS))
    assert not np.array_equal(model.orders[0], model.orders[1])
    assert run.history[-1]["train_loss"] < run.history[0]["train_loss"]
    assert all(row["seconds"] >= 0 for row in run.history)


class FakeTime:
    """A clock that moves one second each time it is read: each epoch lasts 1 s."""

    def __init__(self):
        self.now = 0.0

    def perf_counter(self):
        self.now += 1.0
        return self.now


def test_the_time_budget_stops_before_an_epoch(tmp_path, monkeypatch):
    monkeypatch.setattr(trainer, "time", FakeTime())
    run = run_training(Regression().task(), options(tmp_path, max_epochs=10,
                                                     max_seconds=2.5))
    assert run.stopped == "time_limit" and run.epoch == 3
    assert run.seconds == 3.0 and [row["seconds"] for row in run.history] == [1.0] * 3


def test_a_task_cut_by_the_budget_inside_an_epoch_ends_the_run(tmp_path, monkeypatch):
    monkeypatch.setattr(trainer, "time", FakeTime())
    model = Regression()

    def cut_in_two(epoch, order, clock):
        row = model.train_epoch(epoch, order, clock)
        return None if epoch == 2 and clock.exhausted() else row

    run = run_training(model.task(train_epoch=cut_in_two),
                       options(tmp_path, max_epochs=10, max_seconds=1.5))
    assert run.stopped == "time_limit" and run.epoch == 1 and len(run.history) == 1
    assert run.seconds > 1.5  # the cut epoch's seconds count


def test_patience_stops_and_the_best_checkpoint_is_kept(tmp_path):
    model = Regression(losses=[1.0, 0.5, 0.6, 0.7, 0.4, 0.3])
    snapshots = []
    run = run_training(model.task(), options(
        tmp_path, max_epochs=6, patience=2,
        on_epoch=lambda row: snapshots.append(weights(model.module))))
    assert run.stopped == "early_stopping" and run.epoch == 4
    assert run.best == {"loss": 0.5, "epoch": 2} and run.bad_epochs == 2
    assert [epoch for epoch, _ in model.checkpoints] == [1, 2]
    kept = model.checkpoints[-1][1]
    assert all(torch.equal(kept[k], snapshots[1][k]) for k in kept)  # epoch 2's weights
    assert not all(torch.equal(kept[k], snapshots[3][k]) for k in kept)
    assert run.curves == curves_path(tmp_path / "m.pt") and run.curves.read_text() == "4"
    payload = torch.load(resume_path(tmp_path / "m.pt"), weights_only=True)
    assert payload["epoch"] == 4 and payload["stopped"] == "early_stopping"
    again = run_training(Regression(losses=model.losses).task(),
                         options(tmp_path, max_epochs=6, patience=2, resume=True))
    assert again.stopped == "early_stopping" and again.epoch == 4


def test_a_resumed_run_ends_as_the_straight_run(tmp_path):
    straight_model = Regression()
    straight = run_training(straight_model.task(), options(tmp_path, "a.pt"))
    run_training(Regression().task(), options(tmp_path, "b.pt", max_epochs=2))
    model = Regression()
    resumed = run_training(model.task(), options(tmp_path, "b.pt", resume=True))
    assert resumed.resumed_from == 2 and resumed.epoch == 4
    assert [r["train_loss"] for r in resumed.history] == [r["train_loss"]
                                                          for r in straight.history]
    assert [r["validation_loss"] for r in resumed.history] == [
        r["validation_loss"] for r in straight.history]
    left, right = weights(model.module), weights(straight_model.module)
    assert all(torch.equal(left[k], right[k]) for k in left)
    done = run_training(Regression().task(), options(tmp_path, "b.pt", resume=True))
    assert done.stopped == "already_done" and done.epoch == 4
    other = ResumeFormat(FORMAT.name, 1, {"lr": 0.1})
    with pytest.raises(InputError, match="another training run"):
        run_training(Regression().task(), options(tmp_path, "b.pt", resume=True,
                                                  resume_format=other))


def test_ctrl_c_inside_an_epoch_keeps_the_last_finished_one(tmp_path):
    straight = run_training(Regression().task(), options(tmp_path, "a.pt"))
    stream = io.StringIO()
    with pytest.raises(KeyboardInterrupt):
        run_training(Regression(stop_in=3).task(), options(tmp_path, "b.pt", stream=stream))
    said = stream.getvalue().strip()
    assert said.startswith("training interrupted in epoch 3: best checkpoint")
    assert str(resume_path(tmp_path / "b.pt")) in said and "(after epoch 2)" in said
    payload = torch.load(resume_path(tmp_path / "b.pt"), weights_only=True)
    assert payload["epoch"] == 2 and len(payload["history"]) == 2
    resumed = run_training(Regression().task(), options(tmp_path, "b.pt", resume=True))
    assert resumed.resumed_from == 2
    assert [r["train_loss"] for r in resumed.history] == [r["train_loss"]
                                                          for r in straight.history]
    quiet = io.StringIO()
    with pytest.raises(KeyboardInterrupt):
        run_training(Regression(stop_in=1).task(), options(tmp_path, "c.pt", stream=quiet))
    assert quiet.getvalue() == "training interrupted in epoch 1: nothing saved yet\n"
    assert not resume_path(tmp_path / "c.pt").exists()


def test_progress_lines_say_the_time_left_until_the_last_epoch(tmp_path):
    stream = io.StringIO()
    run_training(Regression().task(), options(tmp_path, max_epochs=3, progress=True,
                                              stream=stream))
    lines = stream.getvalue().splitlines()
    assert [line.split(",")[0] for line in lines] == ["epoch 1 *", "epoch 2 *", "epoch 3 *"]
    assert all("left at most" in line for line in lines[:2])
    assert "left" not in lines[2]


def test_the_latest_mode_saves_every_n_epochs_at_the_end_and_on_ctrl_c(tmp_path):
    model = Regression(stop_in=6)
    saved = []

    def save(run):
        saved.append(run.epoch)

    latest = {"keep": "latest", "save_every": 2, "max_epochs": None, "patience": None,
              "limit_reason": "instances", "done_reason": None, "loop_keys": ("history",)}
    stream = io.StringIO()
    with pytest.raises(KeyboardInterrupt):
        run_training(model.task(evaluate=None, save_checkpoint=save, shuffle=None,
                                train_epoch=lambda epoch, order, clock: model.train_epoch(
                                    epoch, np.arange(ROWS), clock),
                                interrupted_line=lambda run, epoch: f"cut in {epoch}"),
                     options(tmp_path, stream=stream, **latest))
    assert saved == [2, 4, 5] and stream.getvalue() == "cut in 6\n"  # 5: on Ctrl-C
    payload = torch.load(resume_path(tmp_path / "m.pt"), weights_only=True)
    assert len(payload["history"]) == 5 and "epoch" not in payload and "best" not in payload
    assert curves_path(tmp_path / "m.pt").read_text() == "5"
    model = Regression()
    run = run_training(model.task(evaluate=None, save_checkpoint=save, shuffle=None,
                                  train_epoch=lambda epoch, order, clock: model.train_epoch(
                                      epoch, np.arange(ROWS), clock)),
                       options(tmp_path, **{**latest, "max_epochs": 7}, resume=True))
    assert run.resumed_from == 5 and run.epoch == 7 and run.stopped == "instances"
    assert saved[3:] == [7, 7]  # every 2 epochs of this run, then at the end


def test_bad_driver_options_are_refused():
    with pytest.raises(ValueError, match="keep"):
        options(keep="newest")
    with pytest.raises(ValueError, match="save_every"):
        options(save_every=0)
    with pytest.raises(ValueError, match="resume needs"):
        options(resume=True)
    with pytest.raises(ValueError, match="loop keys"):
        options(loop_keys=("epochs",))


def test_the_shared_cli_options_keep_order_defaults_and_help():
    parser = argparse.ArgumentParser()
    group = parser.add_argument_group("training")
    add_training_options(group, {"lr": 1e-3, "max_epochs": 30, "out": "m.pt",
                                 "resume": False, "train_seconds": None},
                         helps={"lr": "Adam learning rate"})
    actions = {a.dest: a for a in group._group_actions}
    assert list(actions) == ["lr", "max_epochs", "out", "resume", "train_seconds"]
    assert actions["lr"].help == "Adam learning rate" and actions["lr"].default == 1e-3
    assert actions["max_epochs"].help == "epochs at most"
    assert actions["train_seconds"].metavar == "SECONDS"
    args = parser.parse_args(["--lr", "0.5", "--resume", "--out", "x.pt"])
    assert args.lr == 0.5 and args.resume and str(args.out) == "x.pt"
    assert parser.parse_args([]).max_epochs == 30 and not parser.parse_args([]).resume
    with pytest.raises(ValueError, match="unknown training options"):
        add_training_options(argparse.ArgumentParser(), {"epochs": 3})
    with pytest.raises(ValueError, match="switch"):
        add_training_options(argparse.ArgumentParser(), {"resume": True})


def test_the_driver_imports_no_problem_and_the_options_no_numpy(python_output):
    code = ("import sys; import maneuver.plugins.learning.trainer_options; "
            "print('numpy' in sys.modules, 'torch' in sys.modules); "
            "import maneuver.plugins.learning.trainer; "
            "print('torch' in sys.modules, "
            "any(m.startswith('maneuver.problems') for m in sys.modules))")
    assert python_output(code).split() == ["False", "False", "False", "False"]
