"""The feasibility MLP and its baseline (thesis §5.2.2): training, checkpoints, resume."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="needs the 'learn' extra: pip install "
                                            "'maneuver[learn]'")

from maneuver.errors import InputError, ModelError  # noqa: E402
from maneuver.plugins.learning.checkpoints import load_checkpoint  # noqa: E402
from maneuver.plugins.learning.models import LoadedModel, ModelOptions  # noqa: E402
from maneuver.problems.multicriteria.learning.dataset import (  # noqa: E402
    FEATURES,
    generate_dataset,
    load_dataset,
)
from maneuver.problems.multicriteria.learning.networks import (  # noqa: E402
    LOGREG,
    MLP,
    PROBLEM,
    build_feasibility_mlp,
    load_feasibility_checkpoint,
    predict,
)
from maneuver.problems.multicriteria.learning.training import (  # noqa: E402
    TrainingOptions,
    logreg_path,
    split_by_mission,
    train_feasibility,
)
from maneuver.problems.multicriteria.terrain import generate_terrain  # noqa: E402
from maneuver.specs import ModelSpec  # noqa: E402

TINY = {"hidden": (16, 16, 8), "batch_size": 64, "patience": 10, "lr": 3e-3}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    folder = tmp_path_factory.mktemp("data")
    generate_dataset(generate_terrain(40, 0), folder, batches=8, missions_per_batch=15,
                     seed=0, progress=False)
    return load_dataset(folder)


@pytest.fixture(scope="module")
def trained(dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("model") / "f.pt"
    report = train_feasibility(dataset, TrainingOptions(max_epochs=3, **TINY),
                               checkpoint_path=out, progress=False)
    return out, report


def test_the_split_keeps_missions_together_and_is_seeded(dataset):
    train, validation = split_by_mission(dataset, 0.2, seed=0)
    assert len(train) + len(validation) == len(dataset)
    assert not set(dataset.missions[train]) & set(dataset.missions[validation])
    share = len(set(dataset.missions[validation])) / len(set(dataset.missions))
    assert share == pytest.approx(0.2, abs=0.02)
    assert np.array_equal(split_by_mission(dataset, 0.2, seed=0)[1], validation)
    assert not np.array_equal(split_by_mission(dataset, 0.2, seed=1)[1], validation)


def test_training_lowers_the_loss_of_both_models(trained):
    _, report = trained
    for part in (report.mlp, report.logreg):
        assert part.train_loss < part.initial_train_loss
        assert 0.0 <= part.validation_accuracy <= 1.0
    assert report.mlp.epochs == 3 and report.train_rows + report.validation_rows > 100


def test_the_checkpoints_record_the_features_and_normalisation(trained, dataset):
    out, report = trained
    _, metadata = load_checkpoint(out, architecture=MLP, problem=PROBLEM)
    hyper = metadata.hyperparameters
    assert hyper["features"] == list(FEATURES) and hyper["hidden"] == [16, 16, 8]
    train, _ = split_by_mission(dataset, 0.2, seed=0)
    assert hyper["mean"] == pytest.approx(dataset.features[train].mean(axis=0).tolist())
    assert hyper["std"] == pytest.approx(dataset.features[train].std(axis=0).tolist())
    assert metadata.training["validation_accuracy"] == pytest.approx(
        report.mlp.validation_accuracy)
    _, logreg = load_checkpoint(logreg_path(out), architecture=LOGREG, problem=PROBLEM)
    assert logreg.hyperparameters["mean"] == hyper["mean"]


def test_a_checkpoint_loads_back_and_predicts_probabilities(trained, dataset):
    out, _ = trained
    module = load_feasibility_checkpoint(out)
    p = predict(module, dataset.features[:50])
    assert p.shape == (50,) and np.all((p >= 0) & (p <= 1))
    assert np.array_equal(p, predict(load_feasibility_checkpoint(out), dataset.features[:50]))


def test_a_checkpoint_is_refused_for_another_architecture(trained):
    out, _ = trained
    with pytest.raises(ModelError, match=r"architecture 'mlp-feasibility', expected "
                                         r"'logreg-feasibility'") as caught:
        load_feasibility_checkpoint(out, architecture=LOGREG)
    assert str(out) in str(caught.value) and "metadata.architecture" in str(caught.value)
    with pytest.raises(ModelError, match="expected 'mlp-feasibility'"):
        load_feasibility_checkpoint(logreg_path(out), architecture=MLP)


def test_the_model_spec_loads_the_mlp_and_refuses_the_baseline(mc_host, trained, dataset):
    out, _ = trained
    spec = mc_host.registry.get(ModelSpec, "feasibility_mlp")
    assert spec.architecture == MLP and spec.applies_to == (PROBLEM,)
    model = spec.factory(ModelOptions(checkpoint=str(out)))
    assert isinstance(model, LoadedModel) and model.architecture == MLP
    assert np.array_equal(predict(model.module, dataset.features[:20]),
                          predict(load_feasibility_checkpoint(out), dataset.features[:20]))
    with pytest.raises(ModelError, match=r"metadata\.architecture"):
        spec.factory(ModelOptions(checkpoint=str(logreg_path(out))))


def test_a_training_resumes_where_it_stopped(dataset, tmp_path):
    out = tmp_path / "r.pt"
    first = train_feasibility(dataset, TrainingOptions(max_epochs=2, **TINY),
                              checkpoint_path=out, progress=False)
    resumed = train_feasibility(dataset, TrainingOptions(max_epochs=4, **TINY),
                                checkpoint_path=out, resume=True, progress=False)
    straight = train_feasibility(dataset, TrainingOptions(max_epochs=4, **TINY),
                                 checkpoint_path=tmp_path / "s.pt", progress=False)
    assert first.mlp.epochs == 2
    assert resumed.mlp.resumed_from_epoch == 2 and resumed.mlp.epochs == 4
    assert [row["epoch"] for row in resumed.mlp.history] == [1, 2, 3, 4]
    assert resumed.mlp.history[-1]["train_loss"] == pytest.approx(
        straight.mlp.history[-1]["train_loss"], rel=1e-4)
    with pytest.raises(InputError, match=r"field 'config\.lr': the resume file was "
                                         r"written by another training run"):
        train_feasibility(dataset, TrainingOptions(max_epochs=5, **{**TINY, "lr": 1e-2}),
                          checkpoint_path=out, resume=True, progress=False)


def test_the_mlp_has_four_layers_batch_norm_dropout_and_a_sigmoid():
    module = build_feasibility_mlp(features=list(FEATURES), mean=[0.0] * 5, std=[1.0] * 5)
    linear = [m for m in module.modules() if isinstance(m, torch.nn.Linear)]
    assert len(linear) == 4 and linear[-1].out_features == 1
    assert sum(isinstance(m, torch.nn.BatchNorm1d) for m in module.modules()) == 3
    assert all(m.p == 0.1 for m in module.modules() if isinstance(m, torch.nn.Dropout))
    module.eval()
    out = module(torch.randn(7, 5) * 100)
    assert out.shape == (7,) and bool(((out >= 0) & (out <= 1)).all())
