"""Training the DTNU MPNN and ``maneuver train dtnu`` (thesis §6.2.4-§6.2.6): labels
aligned to the active nodes, a loss that falls, checkpoints that load and guide the
search to the same verdicts as dtnu/ts, interruption and exact resume, early
stopping, one-line refusals."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pytest

from maneuver.testing import needs_extra

torch = needs_extra("torch", "learn")

import maneuver  # noqa: E402
from maneuver.budget import Budget  # noqa: E402
from maneuver.cli.main import build_parser  # noqa: E402
from maneuver.errors import InputError, ManeuverError, ModelError  # noqa: E402
from maneuver.plugins.learning import ModelOptions  # noqa: E402
from maneuver.plugins.learning.checkpoints import (  # noqa: E402
    CheckpointMetadata,
    save_checkpoint,
)
from maneuver.problems.dtnu.generators import GeneratorConfig  # noqa: E402
from maneuver.problems.dtnu.learning import training  # noqa: E402
from maneuver.problems.dtnu.learning.dataset import open_for_append  # noqa: E402
from maneuver.problems.dtnu.learning.networks import (  # noqa: E402
    build_dtnu_mpnn,
    default_hyperparameters,
    load_dtnu_model,
    save_dtnu_checkpoint,
)
from maneuver.problems.dtnu.learning.simulations import (  # noqa: E402
    dtnu_for_index,
    generation_parameters,
    simulate_dtnu,
)
from maneuver.problems.dtnu.learning.training import (  # noqa: E402
    Evaluation,
    encode_example,
    encode_examples,
    resume_path,
    train_model,
)
from maneuver.testing import plugin_host_for_tests  # noqa: E402

#: Small DTNUs whose every root child is settled by its first exploration.
SIZES = GeneratorConfig(controllables=(3, 5), uncontrollables=(1, 1), disjuncts=(1, 2),
                        link_intervals=(1, 2), bounds=(0, 20))
SEED, NU, TAU = 21, 2, 20.0
TINY = {"width": 8, "layers": 2, "edge_hidden": 16, "dropout": 0.1}


pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def examples():
    """Examples of engineer B's randomized simulations on a few small DTNUs."""
    return [simulate_dtnu(dtnu_for_index(SEED, i, SIZES), nu=NU, tau=TAU, seed=i, index=i,
                          validate=False)
            for i in range(16)]


@pytest.fixture(scope="module")
def encoded(examples):
    return encode_examples(examples)


def quiet(**options):
    return {"progress": False, "stream": io.StringIO(), "curves": False, **options}


# -- examples -> graphs ----------------------------------------------------------------


def test_labels_follow_the_active_nodes(examples, encoded):
    assert len(encoded) + encoded.dropped == len(examples) and len(encoded) > 8
    ones = zeros = 0
    for example in examples:
        graph, labels, labelled = encode_example(example)
        active = np.flatnonzero(graph.active)
        for node, name in zip(active, graph.active_names, strict=True):
            expected = example.wait_label if name is None else example.labels.get(name)
            assert labelled[node] == (expected is not None)
            if expected is not None:
                assert labels[node] == expected
                ones += expected
                zeros += 1 - expected
        assert not labelled[~graph.active].any()  # only active nodes carry a label
    assert ones and zeros  # both classes occur: the accuracies below mean something
    assert encoded.nodes == ones + zeros and encoded.ones == ones


def test_an_unlabelled_active_node_is_masked_and_an_example_without_labels_dropped(
        examples):
    example = next(e for e in examples if len(e.labels) >= 2)
    name = sorted(example.labels)[0]
    partial = type(example)(**{**example.__dict__,
                               "labels": {k: v for k, v in example.labels.items()
                                          if k != name}})
    graph, _, labelled = encode_example(partial)
    node = np.flatnonzero(graph.active)[graph.active_names.index(name)]
    assert not labelled[node] and labelled.sum() == encode_example(example)[2].sum() - 1
    empty = type(example)(**{**example.__dict__, "labels": {}, "wait_label": None})
    assert encode_examples([empty]).dropped == 1 and not len(encode_examples([empty]))


# -- training --------------------------------------------------------------------------


def test_training_steps_lower_the_loss(encoded):
    torch.manual_seed(0)
    module = build_dtnu_mpnn(**default_hyperparameters(**{**TINY, "dropout": 0.0}))
    optimizer = torch.optim.Adam(module.parameters(), lr=1e-2)
    batch, labels, mask = training._batch(encoded, range(len(encoded)), torch.device("cpu"))
    from maneuver.plugins.learning.mpnn import masked_bce_with_logits

    module.train()
    losses = []
    for _ in range(40):
        loss = masked_bce_with_logits(training._forward(module, batch), labels, mask)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(float(loss.detach()))
    assert losses[-1] < 0.8 * losses[0]


def test_three_epochs_write_a_checkpoint_that_guides_to_the_same_verdicts(
        encoded, tmp_path):
    out = tmp_path / "models" / "m.pt"
    report = train_model(encoded, hyperparameters=TINY, optimizer="adam", lr=1e-2,
                         batch_size=4, max_epochs=3, patience=10, checkpoint_path=out,
                         data_summary={"nu": NU, "tau": TAU},
                         **quiet(curves=True))
    assert report.epochs == 3 and report.stopped == "max_epochs"
    assert report.checkpoint == out and out.is_file() and resume_path(out).is_file()
    assert report.train_examples + report.validation_examples == len(encoded)
    assert 0.0 <= report.node_accuracy <= 1.0
    assert report.curves is None or report.curves.is_file()
    model = load_dtnu_model(ModelOptions(checkpoint=str(out)))
    summary = model.metadata.training
    assert summary["nu"] == NU and summary["tau"] == TAU and summary["device"] == "cpu"
    assert summary["epochs"] == report.best_epoch
    assert summary["validation_node_accuracy"] == pytest.approx(report.node_accuracy)
    assert summary["instances"] == len(encoded)
    stack_file = tmp_path / "guided.toml"
    stack_file.write_text(
        'problem = "dtnu"\n[solver]\nname = "rtdc"\n[backend]\nname = "dtn_auto"\n'
        '[child_order]\nname = "mpnn_order"\nmax_depth = 15\n'
        f'[model]\nname = "mpnn_dtnu"\ncheckpoint = "{out.as_posix()}"\n',
        encoding="utf-8")
    guided, plain = maneuver.load_stack(stack_file), maneuver.load_stack("dtnu/ts")
    verdicts = set()
    for index in (100, 102, 103, 108):  # quick ones, both verdicts
        dtnu = dtnu_for_index(SEED, index, SIZES)
        expected = plain.solve(dtnu, Budget(time_limit=30)).status
        assert guided.solve(dtnu, Budget(time_limit=30)).status == expected
        verdicts.add(expected)
    assert verdicts == {"controllable", "not_controllable"}


def test_interrupted_training_resumes_to_the_same_end(encoded, tmp_path):
    options = {"hyperparameters": TINY, "optimizer": "adam", "lr": 1e-2, "batch_size": 4,
               "max_epochs": 4, "patience": 10}
    whole = train_model(encoded, checkpoint_path=tmp_path / "a.pt", **options, **quiet())

    def stop_after_two(row):
        if row["epoch"] == 2:
            raise KeyboardInterrupt

    stream = io.StringIO()
    out = tmp_path / "b.pt"
    with pytest.raises(KeyboardInterrupt):
        train_model(encoded, checkpoint_path=out, on_epoch=stop_after_two, **options,
                    **quiet(stream=stream))
    said = stream.getvalue()
    assert "interrupted" in said and str(resume_path(out)) in said and "--resume" in said
    resumed = train_model(encoded, checkpoint_path=out, resume=True, **options, **quiet())
    assert resumed.resumed_from_epoch == 2 and resumed.epochs == whole.epochs == 4
    for left, right in zip(resumed.history, whole.history, strict=True):
        for key in ("epoch", "train_loss", "validation_loss", "validation_node_accuracy"):
            assert left[key] == pytest.approx(right[key], rel=1e-5, nan_ok=True), key
    assert resumed.best_epoch == whole.best_epoch
    again = train_model(encoded, checkpoint_path=out, resume=True, **options, **quiet())
    assert again.stopped == "already_done" and again.epochs == 4
    with pytest.raises(InputError, match="another training run"):
        train_model(encoded, checkpoint_path=out, resume=True,
                    **{**options, "lr": 1e-3}, **quiet())


def test_early_stopping_after_patience_epochs(encoded, tmp_path, monkeypatch):
    losses = iter([1.0, 0.5, 0.6, 0.7, 0.4, 0.3])
    monkeypatch.setattr(training, "evaluate",
                        lambda *a, **k: Evaluation(next(losses), 0.5, 0.5, 1))
    report = train_model(encoded, hyperparameters=TINY, max_epochs=6, patience=2,
                         checkpoint_path=tmp_path / "m.pt", **quiet())
    assert report.stopped == "early_stopping" and report.epochs == 4
    assert report.best_epoch == 2 and report.best_validation_loss == 0.5
    assert [row["validation_loss"] for row in report.history] == [1.0, 0.5, 0.6, 0.7]


def test_a_checkpoint_of_another_architecture_is_refused(tmp_path):
    module = build_dtnu_mpnn(**default_hyperparameters(**TINY))
    other = tmp_path / "other.pt"
    save_checkpoint(other, module, CheckpointMetadata(
        architecture="gcn-itinerary", problem="dtnu",
        hyperparameters=default_hyperparameters(**TINY), graph_fingerprint=None,
        training={}))
    with pytest.raises(ModelError, match="gcn-itinerary"):
        load_dtnu_model(ModelOptions(checkpoint=str(other)))
    wider = tmp_path / "wider.pt"
    save_dtnu_checkpoint(wider, module, {**default_hyperparameters(**TINY),
                                         "node_in": 99}, {})
    with pytest.raises(ModelError, match="node"):
        load_dtnu_model(ModelOptions(checkpoint=str(wider)))


# -- the command -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def host():
    return plugin_host_for_tests()  # the trainer is a built-in


def command(host, *argv):
    args = build_parser(host).parse_args(["train", "dtnu", *argv])
    return args.handler(args, host)


@pytest.fixture
def dataset_file(examples, tmp_path):
    path = tmp_path / "data.jsonl"
    _, writer = open_for_append(path, generation_parameters(seed=SEED, sizes=SIZES, nu=NU,
                                                            tau=TAU))
    with writer:
        writer.append(examples)
    return path


def test_registration_imports_no_torch(python_output):
    code = ("import sys; import maneuver.problems.dtnu.plugin as m; "
            "m.maneuver_register_trainers(); print('torch' in sys.modules, 'numpy' in sys.modules)")
    assert python_output(code).split() == ["False", "False"]
    from maneuver.problems.dtnu.plugin import maneuver_register_trainers

    assert [spec.name for spec in maneuver_register_trainers()] == ["dtnu"]


def test_cli_generates_trains_and_resumes(host, tmp_path, capsys):
    data, out = tmp_path / "sim.jsonl", tmp_path / "models" / "m.pt"
    base = ["--dataset", str(data), "--generate", "10", "--nu", "2", "--tau", "20",
            "--controllables", "3-4", "--uncontrollables", "1", "--seed", "3",
            "--workers", "1", "--width", "8", "--layers", "2", "--edge-hidden", "16",
            "--optimizer", "adam", "--lr", "1e-2", "--batch-size", "4", "--out", str(out)]
    assert command(host, *base, "--max-epochs", "2") == 0
    text = capsys.readouterr().out
    assert "data: 10 DTNUs" in text and "node accuracy" in text and "top-1" in text
    assert "labels:" in text and str(out) in text and "device cpu" in text
    assert out.is_file() and resume_path(out).is_file() and data.is_file()
    assert command(host, *base, "--max-epochs", "3", "--resume") == 0
    assert "3 epochs" in capsys.readouterr().out
    model = load_dtnu_model(ModelOptions(checkpoint=str(out)))
    assert model.metadata.training["dataset_examples"] == 10
    assert model.metadata.hyperparameters["width"] == 8


@pytest.mark.parametrize(("argv", "field"), [
    (["--batch-size", "0"], "--batch-size"),
    (["--max-epochs", "0"], "--max-epochs"),
    (["--patience", "0"], "--patience"),
    (["--threads", "0"], "--threads"),
    (["--layers", "0"], "--layers"),
    (["--lr", "-1"], "--lr"),
    (["--lr", "nan"], "--lr"),
    (["--dropout", "1"], "--dropout"),
    (["--nu", "0"], "--nu"),
    (["--tau", "0"], "--tau"),
    (["--generate", "0"], "--generate"),
    (["--controllables", "5-3"], "--controllables"),
    (["--controllables", "x"], "--controllables"),
    (["--controllables", "2-4", "--uncontrollables", "3"], "--uncontrollables"),
    (["--seed", "-1"], "--seed"),
    (["--resume"], "--resume"),
    (["--out", "TMP"], "--out"),
    (["--dataset", "MISSING"], "--dataset"),
    (["--dataset", "TMP"], "--dataset"),
    (["--device", "gpu"], "--device"),
    (["--workers", "0", "--generate", "3", "--dataset", "MISSING"], "--workers"),
    (["--executor", "nope", "--generate", "3", "--dataset", "MISSING"], "nope"),
])
def test_bad_options_are_refused_in_one_line_before_any_work(host, dataset_file, tmp_path,
                                                             argv, field):
    places = {"TMP": str(tmp_path), "MISSING": str(tmp_path / "none.jsonl")}
    argv = [places.get(a, a) for a in argv]
    with pytest.raises(ManeuverError) as caught:
        command(host, "--dataset", str(dataset_file), "--out", str(tmp_path / "m.pt"),
                "--nu", "1", "--tau", "0.1", "--controllables", "3-4", "--uncontrollables",
                "1", *argv)
    assert field in str(caught.value) and "\n" not in str(caught.value)
    assert not (tmp_path / "m.pt").exists() and not (tmp_path / "none.jsonl").exists()


def test_cli_trains_on_an_existing_dataset(host, dataset_file, tmp_path, capsys):
    out = tmp_path / "m.pt"
    assert command(host, "--dataset", str(dataset_file), "--width", "8", "--layers", "2",
                   "--edge-hidden", "16", "--max-epochs", "1", "--out", str(out)) == 0
    text = capsys.readouterr().out
    assert "generation 0.0" in text and "16 DTNUs" in text
    summary = load_dtnu_model(ModelOptions(checkpoint=str(out))).metadata.training
    assert summary["nu"] == NU and summary["optimizer"] == "adagrad"
    assert summary["lr"] == 1e-4 and summary["threads"] == 1
    assert math.isfinite(summary["validation_loss"])


def test_shipped_mpnn_stacks_name_the_packaged_checkpoint():
    import tomllib

    folder = Path(maneuver.problems.dtnu.__file__).parent / "stacks"
    for name, depth in (("mpnn-ts.toml", 15), ("mpnn-ts-60.toml", 60)):
        data = tomllib.loads((folder / name).read_text(encoding="utf-8"))
        assert data["child_order"] == {"name": "mpnn_order", "max_depth": depth,
                                       "threads": 1}
        assert data["model"] == {"name": "mpnn_dtnu", "checkpoint":
                                 "package:maneuver.problems.dtnu.learning/mpnn-dtnu.pt"}
        assert data["solver"] == {"name": "rtdc"} and data["backend"]["name"] == "dtn_auto"


def test_incremental_training_guides_the_generation_of_larger_dtnus(host, encoded, tmp_path,
                                                                    capsys):
    """A model trained on small DTNUs orders each child's first exploration of larger
    ones (thesis §7.2, future work 3): the labels are proofs whatever the order, so they
    agree with the progress-first generation wherever both decided; the dataset records
    the guide by its SHA-256, so a resume with another model is refused."""
    small = tmp_path / "small.pt"
    train_model(encoded, hyperparameters=TINY, optimizer="adam", lr=1e-2, batch_size=4,
                max_epochs=2, patience=10, checkpoint_path=small, **quiet())
    guided, plain = tmp_path / "guided.jsonl", tmp_path / "plain.jsonl"
    common = ["--generate", "6", "--nu", "1", "--tau", "20", "--controllables", "5-6",
              "--uncontrollables", "1", "--seed", "5", "--workers", "1", "--width", "8",
              "--layers", "2", "--edge-hidden", "16", "--max-epochs", "1"]
    assert command(host, "--dataset", str(guided), "--guide", str(small),
                   "--out", str(tmp_path / "g.pt"), *common) == 0
    assert command(host, "--dataset", str(plain), "--out", str(tmp_path / "p.pt"),
                   *common) == 0
    capsys.readouterr()
    from maneuver.problems.dtnu.learning.dataset import read_dataset

    first, second = read_dataset(guided), read_dataset(plain)
    assert first.parameters["first_exploration"] == "guided"
    assert first.parameters["guide"]["sha256"] and "guide" not in second.parameters
    by_index = {example.index: example for example in second.examples}
    compared = 0
    for example in first.examples:
        other = by_index[example.index]
        for mine, theirs in zip(example.outcomes, other.outcomes, strict=True):
            assert mine.action == theirs.action
            if "timed_out" not in (mine.outcome, theirs.outcome):
                assert mine.label == theirs.label
                compared += 1
    assert compared > 10
    other_model = tmp_path / "other.pt"
    train_model(encoded, hyperparameters={**TINY, "width": 12}, optimizer="adam", lr=1e-2,
                batch_size=4, max_epochs=1, patience=10, checkpoint_path=other_model,
                **quiet())
    with pytest.raises(ManeuverError):
        command(host, "--dataset", str(guided), "--guide", str(other_model),
                "--out", str(tmp_path / "g2.pt"), *common)
    with pytest.raises(ManeuverError, match="--guide"):
        command(host, "--dataset", str(tmp_path / "x.jsonl"), "--first-exploration",
                "guided", "--out", str(tmp_path / "x.pt"), *common)


def test_dynamic_only_indices_are_proven_not_strongly_controllable() -> None:
    """The training data of the searches no fixed schedule spares: each index is the
    first of its draws the exact strong check proves not strongly controllable, the
    same on every call, and the dataset's header says so."""
    from maneuver.budget import Budget
    from maneuver.plugins.backends.temporal.dispatch import solve_dtn
    from maneuver.problems.dtnu.learning.simulations import generation_parameters
    from maneuver.problems.dtnu.solvers.state import compile_dtnu
    from maneuver.problems.dtnu.solvers.strong import check_strong

    first = dtnu_for_index(SEED, 0, SIZES, dynamic_only=True)
    assert dtnu_for_index(SEED, 0, SIZES, dynamic_only=True).name == first.name
    for index, dtnu in ((0, first), (1, dtnu_for_index(SEED, 1, SIZES, dynamic_only=True))):
        assert dtnu.name.startswith(f"sim-{SEED}-{index}-")
        # on the MILP backend, not the backend that drew it
        outcome = check_strong(compile_dtnu(dtnu), lambda dtn, deadline=None:
                               solve_dtn(dtn, deadline, "milp"),
                               Budget(time_limit=30).start())
        assert outcome.status == "not_strong"
    header = generation_parameters(seed=SEED, sizes=SIZES, nu=NU, tau=TAU, dynamic_only=True)
    assert header["dynamic_only"] is True
    assert "dynamic_only" not in generation_parameters(seed=SEED, sizes=SIZES, nu=NU, tau=TAU)


def test_dynamic_only_needs_a_generation(host, tmp_path):
    with pytest.raises(ManeuverError, match="--dynamic-only"):
        command(host, "--dataset", str(tmp_path / "x.jsonl"), "--dynamic-only",
                "--out", str(tmp_path / "x.pt"))
