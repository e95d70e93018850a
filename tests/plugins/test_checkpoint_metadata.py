"""Checkpoint metadata that loads but cannot describe the network is refused first.

The metadata rebuilds the network (``build_module(**hyperparameters)``), so sizes
of a million allocate terabytes, negative sizes fail deep inside torch, and a
feature list of another length or a drop rate of 5 raise raw errors.  Each is a
:class:`~maneuver.errors.ModelError` naming the file and the field now, for every
shipped architecture; and a plain pickle is refused on one line, with no torch
warning on stderr.
"""

from __future__ import annotations

import copy
import importlib.resources
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

torch = pytest.importorskip("torch", reason="the learn extra is not installed")

from maneuver.errors import ModelError  # noqa: E402
from maneuver.plugins.learning.models import ModelOptions  # noqa: E402
from maneuver.testing import plugin_host_for_tests  # noqa: E402

HOST = plugin_host_for_tests()
SHIPPED = {
    "feasibility_mlp": ("maneuver.problems.multicriteria.learning", "feasibility-mlp.pt",
                        "hidden", [10**6] * 3),
    "gcn_itinerary_agnostic": ("maneuver.problems.itinerary.learning", "gcn-agnostic.pt",
                               "width", 10**7),
    "mpnn_dtnu": ("maneuver.problems.dtnu.learning", "mpnn-dtnu.pt", "layers", 10**6),
}


def _payload(package: str, name: str) -> dict:
    resource = importlib.resources.files(package) / name
    return torch.load(str(resource), weights_only=True)


def _model_spec(name: str):
    from maneuver.specs import ModelSpec

    return HOST.registry.get(ModelSpec, name)


def _load(spec, path: Path):
    return spec.factory(ModelOptions(checkpoint=str(path)))


@pytest.mark.parametrize("model", sorted(SHIPPED))
@pytest.mark.parametrize("change", ["huge", "negative", "zero", "dropout"])
def test_impossible_hyperparameters_are_refused_before_building(tmp_path, model, change):
    package, name, key, huge = SHIPPED[model]
    payload = copy.deepcopy(_payload(package, name))
    hyper = payload["metadata"]["hyperparameters"]
    if change == "huge":
        hyper[key] = huge
    elif change == "negative":
        hyper[key] = [-5] if isinstance(hyper[key], list) else -5
    elif change == "zero":
        hyper[key] = [0] if isinstance(hyper[key], list) else 0
    else:
        hyper["dropout"] = 5.0
    path = tmp_path / "damaged.pt"
    torch.save(payload, path)
    with pytest.raises(ModelError) as error:
        _load(_model_spec(model), path)
    field = "dropout" if change == "dropout" else key
    assert error.value.field == f"metadata.hyperparameters.{field}"
    assert str(path) in str(error.value)


def test_the_shipped_checkpoints_pass_the_checks(tmp_path):
    for model, (package, name, _key, _huge) in SHIPPED.items():
        path = tmp_path / name
        torch.save(_payload(package, name), path)
        assert _load(_model_spec(model), path).module is not None


def test_a_feature_list_the_model_does_not_read_is_refused(tmp_path):
    package, name, _key, _huge = SHIPPED["feasibility_mlp"]
    payload = copy.deepcopy(_payload(package, name))
    payload["metadata"]["hyperparameters"]["features"] = ["rain", "fog"]
    path = tmp_path / "features.pt"
    torch.save(payload, path)
    with pytest.raises(ModelError, match=r"features must be \['rain', 'fog', 'wind'"):
        _load(_model_spec("feasibility_mlp"), path)


class _Payload:
    def __reduce__(self):
        return (print, ("this must never run",))


def test_a_plain_pickle_is_one_line_without_torch_warnings(tmp_path):
    path = tmp_path / "plain.pt"
    with path.open("wb") as stream:
        pickle.dump({"format": "maneuver-checkpoint", "x": _Payload()}, stream, protocol=4)
    script = ("from maneuver.plugins.learning.checkpoints import load_checkpoint\n"
              "from maneuver.errors import ModelError\n"
              f"try:\n    load_checkpoint({str(path)!r}, architecture='a', problem='p')\n"
              "except ModelError as error:\n    print(error)\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0 and done.stderr == "", done.stderr
    assert "this must never run" not in done.stdout
    assert done.stdout.count("\n") == 1 and str(path) in done.stdout
