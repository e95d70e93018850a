"""The GCN training loop and ``maneuver train itinerary`` (thesis §3.2.3.3, §3.3.2.1,
§3.3.5, §4.2): reports, checkpoints that load and order, interruption and exact
resume, early stopping, the graph-agnostic model across graphs, the command line."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest

from maneuver.testing import needs_extra

torch = needs_extra("torch", "learn")

from maneuver.cli.main import build_parser  # noqa: E402
from maneuver.errors import ConfigError, InputError, ManeuverError  # noqa: E402
from maneuver.plugins.learning import ModelOptions  # noqa: E402
from maneuver.problems.itinerary.formats.graph_formats import graph_to_node_link  # noqa: E402
from maneuver.problems.itinerary.formats.io import read_graph  # noqa: E402
from maneuver.problems.itinerary.generators import random_connected_graph  # noqa: E402
from maneuver.problems.itinerary.learning.backwards_astar import (  # noqa: E402
    backwards_astar_examples,
)
from maneuver.problems.itinerary.learning.networks import (  # noqa: E402
    AGNOSTIC,
    PER_GRAPH,
    GuidedOrder,
    model_specs,
    predict_values,
)
from maneuver.problems.itinerary.learning.training import (  # noqa: E402
    resume_path,
    train_model,
)
from maneuver.problems.itinerary.model import Mission  # noqa: E402
from maneuver.testing import plugin_host_for_tests  # noqa: E402

TINY = {"width": 16, "depth": 2}


pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def graph():
    return random_connected_graph(9, 0.4, seed=3)


@pytest.fixture(scope="module")
def examples(graph):
    """A few hundred to a few thousand backwards A* examples (every |M| <= 4)."""
    data = backwards_astar_examples(graph, seconds=2.0, max_mandatory=4)
    assert len(data) > 300
    return data


def loaded(path, architecture=PER_GRAPH):
    specs = {spec.architecture: spec for spec in model_specs()}
    return specs[architecture].factory(ModelOptions(checkpoint=str(path)))


def quiet(**kwargs):
    return {"progress": False, "stream": io.StringIO(), **kwargs}


# -- the loop --------------------------------------------------------------------------

def test_report_is_sane_and_the_checkpoint_loads_and_orders(graph, examples, tmp_path):
    report = train_model(examples, graph=graph, hyperparameters=TINY, lr=1e-3,
                         max_epochs=4, patience=10, checkpoint_path=tmp_path / "m.pt",
                         **quiet())
    assert report.epochs == len(report.history) == 4
    assert report.train_examples > 0 and report.validation_examples > 0
    assert report.steps == 4 * math.ceil(report.train_examples / 256)
    for row in report.history:
        for key in ("train_loss", "validation_loss"):
            assert math.isfinite(row[key]) and row[key] >= 0
        for key in ("train_accuracy", "validation_accuracy"):
            assert 0.0 <= row[key] <= 1.0
    assert report.best_validation_loss == min(r["validation_loss"] for r in report.history)
    by_size = report.validation_accuracy_by_size
    assert min(by_size) >= 2 and sum(c for c, _ in by_size.values()) == \
        report.validation_examples
    assert sum(c * a for c, a in by_size.values()) / report.validation_examples == \
        pytest.approx(report.best_validation_accuracy)
    model = loaded(tmp_path / "m.pt")
    training = model.metadata.training
    assert model.metadata.graph_fingerprint == graph.fingerprint()
    assert training["validation_accuracy"] == pytest.approx(report.best_validation_accuracy)
    assert training["target"] == "next_mandatory" and training["epochs"] == report.best_epoch
    order = GuidedOrder(model).order(Mission.create(graph, 0, 8, [2, 4, 5, 6]))
    assert sorted(order.tolist()) == [2, 4, 5, 6]
    assert resume_path(tmp_path / "m.pt").is_file()
    if report.curves is not None:
        assert report.curves.read_bytes()[:4] == b"\x89PNG"


def test_first_node_head_masks_to_neighbours(graph, examples, tmp_path):
    report = train_model(examples, graph=graph, head="first", hyperparameters=TINY,
                         lr=1e-3, max_epochs=2, checkpoint_path=tmp_path / "f.pt",
                         curves=False, **quiet())
    assert 0.0 <= report.best_validation_accuracy <= 1.0
    # a node with one neighbour leaves no choice: such examples are left out
    lonely = sum(int(graph.neighbours(u).size < 2) for u in examples.current.tolist())
    assert report.dropped_examples >= lonely


def test_value_head_checkpoint_predicts_costs(graph, examples, tmp_path):
    """The normaliser is folded into the saved output layer: predict_values through
    the loaded checkpoint reproduces the validation loss of the training report."""
    train, validation = examples.split(0.8, seed=0)
    report = train_model(train, validation, graph=graph, head="value",
                         hyperparameters=TINY, lr=1e-3, max_epochs=3, patience=10,
                         checkpoint_path=tmp_path / "v.pt", curves=False, **quiet())
    model = loaded(tmp_path / "v.pt")
    predicted = predict_values(model, graph, validation.current, validation.dest,
                               validation.mandatory)
    scale = model.metadata.training["value_scale"]
    mse = float(np.mean(((predicted - validation.value) / scale) ** 2))
    assert mse == pytest.approx(report.best_validation_loss, rel=1e-3)
    assert math.isnan(report.best_validation_accuracy)


def test_an_interrupted_training_resumes_exactly(graph, examples, tmp_path):
    options = {"graph": graph, "hyperparameters": TINY, "lr": 1e-3, "max_epochs": 4,
               "patience": 10, "curves": False}
    straight = train_model(examples, checkpoint_path=tmp_path / "a.pt", **options, **quiet())

    def stop_after_two(row):
        if row["epoch"] == 2:
            raise KeyboardInterrupt

    stream = io.StringIO()
    with pytest.raises(KeyboardInterrupt):
        train_model(examples, checkpoint_path=tmp_path / "b.pt", on_epoch=stop_after_two,
                    progress=False, stream=stream, **options)
    message = stream.getvalue().strip().splitlines()
    assert len(message) == 1 and "interrupted" in message[0] and "--resume" in message[0]
    assert (tmp_path / "b.pt").is_file() and resume_path(tmp_path / "b.pt").is_file()
    assert str(resume_path(tmp_path / "b.pt")) in message[0]
    resumed = train_model(examples, checkpoint_path=tmp_path / "b.pt", resume=True,
                          **options, **quiet())
    assert resumed.resumed_from_epoch == 2
    assert resumed.epochs == straight.epochs == 4
    assert [r["epoch"] for r in resumed.history] == [1, 2, 3, 4]
    assert resumed.steps == straight.steps
    for mine, theirs in zip(resumed.history, straight.history, strict=True):
        for key in ("train_loss", "validation_loss", "validation_accuracy"):
            assert mine[key] == pytest.approx(theirs[key], rel=1e-5)
    again = train_model(examples, checkpoint_path=tmp_path / "b.pt", resume=True,
                        **options, **quiet())
    assert again.stopped == "already_done" and again.epochs == 4
    with pytest.raises(InputError, match="another training run"):
        train_model(examples, checkpoint_path=tmp_path / "b.pt", resume=True,
                    **{**options, "lr": 5e-4}, **quiet())


def test_early_stopping_on_a_plateau(graph, examples, tmp_path):
    """Learning rate 0, no batch norm nor dropout: the validation loss never moves."""
    report = train_model(examples, graph=graph, lr=0.0, max_epochs=10, patience=1,
                         hyperparameters={**TINY, "batch_norm": False, "dropout": 0.0},
                         checkpoint_path=tmp_path / "p.pt", curves=False, **quiet())
    assert report.stopped == "early_stopping"
    assert report.epochs == 2 and report.best_epoch == 1


def test_agnostic_model_mixes_graphs_and_serves_a_new_one(graph, examples, tmp_path):
    other = random_connected_graph(12, 0.35, seed=5)
    more = backwards_astar_examples(other, seconds=1.0, max_mandatory=3)
    report = train_model([(graph, examples), (other, more)], architecture=AGNOSTIC,
                         hyperparameters=TINY, lr=1e-3, max_epochs=2, batch_size=128,
                         checkpoint_path=tmp_path / "a.pt", curves=False, **quiet())
    assert 0.0 <= report.best_validation_accuracy <= 1.0
    model = loaded(tmp_path / "a.pt", AGNOSTIC)
    assert model.metadata.graph_fingerprint is None
    unseen = random_connected_graph(14, 0.3, seed=8)
    order = GuidedOrder(model).order(Mission.create(unseen, 0, 13, [3, 5, 9]))
    assert sorted(order.tolist()) == [3, 5, 9]
    with pytest.raises(ValueError, match="one graph"):
        train_model([(graph, examples), (other, more)], architecture=PER_GRAPH, **quiet())


def test_value_model_follows_the_protocol_and_fits_targets(graph, examples, tmp_path):
    from maneuver.problems.itinerary.learning.value_iteration import StateBatch
    from maneuver.problems.itinerary.learning.value_model import GcnValueModel

    model = GcnValueModel(graph, hyperparameters=TINY, lr=1e-2, seed=1)
    pick = np.arange(0, len(examples), max(len(examples) // 32, 1))[:32]
    states = StateBatch(examples.current[pick], examples.dest[pick], examples.mandatory[pick])
    targets = examples.value[pick]
    first = model.train_step(states, targets)
    for _ in range(300):
        last = model.train_step(states, targets)
    assert model.steps == 301 and last < first / 10
    predicted = model.predict(states)
    assert predicted.shape == (32,)
    assert np.mean(np.abs(predicted - targets)) < np.mean(np.abs(targets - targets.mean()))
    model.save(tmp_path / "v.pt", {"instances": 32})
    again = predict_values(loaded(tmp_path / "v.pt"), graph, states.current, states.dest,
                           states.mandatory)
    np.testing.assert_allclose(again, predicted, rtol=1e-4)


# -- the command -----------------------------------------------------------------------

@pytest.fixture(scope="module")
def host():
    return plugin_host_for_tests()  # the trainer is a built-in


@pytest.fixture
def graph_file(graph, tmp_path):
    import json

    path = tmp_path / "g.json"
    path.write_text(json.dumps(graph_to_node_link(graph)))
    return path


def command(host, *argv):
    args = build_parser(host).parse_args(["train", "itinerary", *argv])
    return args, args.handler(args, host)


def test_registration_imports_no_torch(python_output):
    code = ("import sys; import maneuver.problems.itinerary.plugin as m; "
            "m.maneuver_register_trainers(); print('torch' in sys.modules)")
    assert python_output(code) == "False"
    from maneuver.problems.itinerary.plugin import maneuver_register_trainers

    assert [spec.name for spec in maneuver_register_trainers()] == ["itinerary"]


def test_cli_trains_and_resumes_end_to_end(host, graph_file, tmp_path, capsys):
    out = tmp_path / "models" / "m.pt"
    base = ["--graph", str(graph_file), "--astar-seconds", "1", "--max-mandatory", "4",
            "--width", "16", "--depth", "2", "--lr", "1e-3", "--out", str(out),
            "--data-dir", str(tmp_path / "data"), "--no-progress"]
    _, code = command(host, *base, "--max-epochs", "2")
    assert code == 0
    text = capsys.readouterr().out
    assert "validation next-mandatory accuracy" in text and "backwards_astar" in text
    assert out.is_file() and resume_path(out).is_file()
    assert list((tmp_path / "data").rglob("*.npz"))
    _, code = command(host, *base, "--max-epochs", "3", "--resume")
    text = capsys.readouterr().out
    assert code == 0 and "resumed after epoch 2" in text and "reused" in text
    assert loaded(out).metadata.training["data_examples"] > 0


def test_cli_teacher_and_value_iteration(host, graph_file, tmp_path, capsys):
    out = tmp_path / "t.pt"
    _, code = command(host, "--graph", str(graph_file), "--method",
                      "backwards-astar+teacher", "--astar-seconds", "0.5",
                      "--max-mandatory", "3", "--mandatory", "2-3",
                      "--teacher-time-limit", "2", "--head", "first",
                      "--width", "16", "--depth", "2", "--max-epochs", "2", "--out",
                      str(out), "--data-dir", str(tmp_path / "data"), "--no-progress")
    assert code == 0 and out.is_file()
    text = capsys.readouterr().out
    assert "validation first-node accuracy" in text
    assert "backwards_astar+teacher" in text and "  teacher: " in text
    assert loaded(out).metadata.training["data"][0]["parts"][1]["instances_solved"] > 0
    assert list((tmp_path / "data").rglob("shard-*.npz"))
    value = tmp_path / "v.pt"
    _, code = command(host, "--graph", str(graph_file), "--method", "value-iteration",
                      "--vi-steps", "150", "--vi-window", "100", "--vi-batch", "8",
                      "--vi-max-mandatory", "2", "--vi-level-every", "50",
                      "--vi-eval-missions", "4", "--width", "16", "--depth", "2",
                      "--out", str(value), "--no-progress")
    text = capsys.readouterr().out
    assert code == 0 and "relative error of V" in text
    model = loaded(value)
    mandatory = np.zeros((1, 9), bool)
    mandatory[0, [2, 3]] = True
    assert np.isfinite(predict_values(model, read_graph(graph_file), [0], [8],
                                      mandatory)).all()


@pytest.mark.parametrize(("argv", "field"), [
    (["--batch-size", "0"], "--batch-size"),
    (["--lr", "-1"], "--lr"),
    (["--dropout", "1"], "--dropout"),
    (["--mandatory", "5-3"], "--mandatory"),
    (["--mandatory", "x"], "--mandatory"),
    (["--astar-seconds", "0"], "--astar-seconds"),
    (["--architecture", "per-graph", "--graph", "GRAPH"], "--architecture"),
    (["--method", "value-iteration", "--head", "next"], "--head"),
    (["--resume"], "--resume"),
    (["--resume", "--data-dir", "DATA"], "--resume"),
    (["--out", "TMP"], "--out"),
    (["--data-dir", "GRAPH"], "--data-dir"),
    (["--device", "gpu"], "device"),
    (["--generated-graphs", "2"], "--generated-graphs"),
    (["--seed", "-1"], "--seed"),
    (["--method", "teacher", "--teacher-stack", "itinerary/nope"], "--teacher-stack"),
])
def test_bad_options_are_refused_in_one_line_before_any_work(host, graph_file, tmp_path,
                                                             argv, field):
    places = {"GRAPH": str(graph_file), "TMP": str(tmp_path), "DATA": str(tmp_path / "data")}
    argv = [places.get(a, a) for a in argv]
    with pytest.raises(ManeuverError) as caught:
        command(host, "--graph", str(graph_file), "--out", str(tmp_path / "m.pt"), *argv)
    assert field in str(caught.value) and "\n" not in str(caught.value)
    assert not (tmp_path / "m.pt").exists()


def test_no_graph_and_unknown_method_are_refused(host, tmp_path):
    with pytest.raises(ConfigError, match="no graph"):
        command(host, "--out", str(tmp_path / "m.pt"))
    with pytest.raises(SystemExit) as caught:
        command(host, "--method", "oracle")
    assert caught.value.code == 2
