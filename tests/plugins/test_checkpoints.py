"""Checkpoints and the model component: round trip, locations, and every refusal."""

from __future__ import annotations

import os
import zipfile

import pytest

torch = pytest.importorskip("torch",
                            reason="needs the 'learn' extra: pip install 'maneuver[learn]'")

from maneuver.errors import ConfigError, ManeuverError, ModelError  # noqa: E402
from maneuver.options import build_options  # noqa: E402
from maneuver.plugins.learning import (  # noqa: E402
    FORMAT,
    CheckpointMetadata,
    LoadedModel,
    ModelOptions,
    check_graph_fingerprint,
    load_checkpoint,
    model_factory,
    model_spec,
    resolve_checkpoint,
    save_checkpoint,
    training_summary,
)

ARCH, PROBLEM = "linear", "toy"


def build_linear(inputs: int, outputs: int) -> torch.nn.Module:
    return torch.nn.Linear(inputs, outputs)


def metadata(**changes) -> CheckpointMetadata:
    values = {"architecture": ARCH, "problem": PROBLEM,
              "hyperparameters": {"inputs": 3, "outputs": 2},
              "training": training_summary(instances=10, seconds=0.5, seed=1, epochs=2)}
    values.update(changes)
    return CheckpointMetadata(**values)


@pytest.fixture
def linear() -> torch.nn.Module:
    torch.manual_seed(0)
    return torch.nn.Linear(3, 2)


@pytest.fixture
def checkpoint(tmp_path, linear):
    return save_checkpoint(tmp_path / "linear.pt", linear, metadata())


def raw_save(path, payload) -> str:
    torch.save(payload, path)
    return str(path)


def payload(**changes):
    data = {"format": FORMAT, "format_version": 1, "metadata": metadata().to_dict(),
            "state_dict": torch.nn.Linear(3, 2).state_dict()}
    data.update(changes)
    return data


# -- round trip ------------------------------------------------------------------------

def test_round_trip_keeps_weights_and_metadata(checkpoint, linear):
    state, meta = load_checkpoint(str(checkpoint), architecture=ARCH, problem=PROBLEM)
    assert meta == metadata(created=meta.created)
    assert meta.training["maneuver_version"]
    assert set(state) == {"weight", "bias"}
    for key, value in linear.state_dict().items():
        assert torch.equal(state[key], value)


def test_a_state_dict_saves_like_a_module(tmp_path, linear):
    path = save_checkpoint(tmp_path / "sd.pt", dict(linear.state_dict()), metadata())
    state, _ = load_checkpoint(path, architecture=ARCH, problem=PROBLEM)
    assert torch.equal(state["weight"], linear.weight.detach())


def test_the_file_is_plain_data_read_with_weights_only(checkpoint):
    data = torch.load(checkpoint, weights_only=True, map_location="cpu")
    assert data["format"] == FORMAT and data["format_version"] == 1
    assert data["metadata"]["architecture"] == ARCH
    assert data["metadata"]["graph_fingerprint"] is None


def test_save_is_atomic_and_refuses_before_writing(tmp_path, linear):
    path = save_checkpoint(tmp_path / "sub" / "m.pt", linear, metadata())
    before = path.read_bytes()
    with pytest.raises(TypeError, match="state_dict"):
        save_checkpoint(path, {"weight": object()}, metadata())
    assert path.read_bytes() == before
    assert sorted(p.name for p in path.parent.iterdir()) == ["m.pt"]  # no temporary left


def test_metadata_holds_plain_data_only():
    with pytest.raises(ModelError, match=r"metadata\.hyperparameters"):
        metadata(hyperparameters={"layer": object()})
    with pytest.raises(ModelError, match=r"metadata\.architecture"):
        metadata(architecture="")


def test_model_factory_gives_an_eval_module_with_the_weights(checkpoint, linear):
    model = model_factory(ARCH, PROBLEM, build_linear)(ModelOptions(checkpoint=str(checkpoint)))
    assert isinstance(model, LoadedModel)
    assert isinstance(model.module, torch.nn.Linear)
    assert not model.module.training
    assert model.device == torch.device("cpu")
    assert model.location == str(checkpoint)
    assert (model.architecture, model.problem) == (ARCH, PROBLEM)
    assert torch.equal(model.module.weight, linear.weight)
    assert model.module.weight.device.type == "cpu"


def test_model_spec_needs_the_learn_extra():
    spec = model_spec("linear_toy", architecture=ARCH, problem=PROBLEM,
                      build_module=build_linear, summary="a test model")
    assert spec.requires == ("torch",) and spec.extra == "learn"
    assert spec.applies_to == (PROBLEM,) and spec.config is ModelOptions
    assert spec.architecture == ARCH


def test_importing_the_package_needs_no_torch(python_output):
    code = ("import sys; sys.modules['torch'] = None; "
            "import maneuver.plugins.learning as m; print(m.ModelOptions(checkpoint='x').device)")
    assert python_output(code) == "cpu"


# -- options ---------------------------------------------------------------------------

def test_options_are_checked_when_the_stack_is_read():
    options = build_options(ModelOptions, {"checkpoint": "m.pt", "device": "cuda:1"},
                            source="s.toml", table="model")
    assert options == ModelOptions(checkpoint="m.pt", device="cuda:1", strict=True)
    with pytest.raises(ConfigError, match=r"s\.toml.*model.*'cpu', 'cuda' or 'cuda:N'"):
        build_options(ModelOptions, {"checkpoint": "m.pt", "device": "gpu"},
                      source="s.toml", table="model")
    with pytest.raises(ConfigError, match="checkpoint"):
        build_options(ModelOptions, {}, source="s.toml", table="model")


# -- refusals --------------------------------------------------------------------------

def test_refuses_another_architecture(checkpoint):
    with pytest.raises(ModelError, match=r"linear\.pt.*metadata\.architecture.*'linear'.*'gcn'"):
        load_checkpoint(checkpoint, architecture="gcn", problem=PROBLEM)


def test_refuses_another_problem(checkpoint):
    with pytest.raises(ModelError, match=r"linear\.pt.*metadata\.problem.*'toy'.*'dtnu'"):
        load_checkpoint(checkpoint, architecture=ARCH, problem="dtnu")


class Arbitrary:
    """An object that weights_only loading must never unpickle."""


def test_refuses_a_pickled_object(tmp_path):
    path = raw_save(tmp_path / "evil.pt", payload(metadata={"obj": Arbitrary()}))
    with pytest.raises(ModelError, match=r"evil\.pt: not a maneuver checkpoint: .*pickled "
                                         r"object .*Arbitrary.*weights_only=True"):
        load_checkpoint(path, architecture=ARCH, problem=PROBLEM)


@pytest.mark.parametrize("content, match", [
    ({"weight": torch.zeros(2)}, "field 'format'.*not a maneuver checkpoint"),
    ([1, 2, 3], "field 'format'.*not a maneuver checkpoint"),
])
def test_refuses_a_torch_file_that_is_no_checkpoint(tmp_path, content, match):
    path = raw_save(tmp_path / "other.pt", content)
    with pytest.raises(ModelError, match=match):
        load_checkpoint(path, architecture=ARCH, problem=PROBLEM)


@pytest.mark.parametrize("data", [b"not a torch file at all", b""])
def test_refuses_garbage(tmp_path, data):
    path = tmp_path / "garbage.pt"
    path.write_bytes(data)
    with pytest.raises(ModelError, match=r"garbage\.pt: not a readable torch file"):
        load_checkpoint(path, architecture=ARCH, problem=PROBLEM)


@pytest.mark.parametrize("version", [2, 0, "1", None, True])
def test_refuses_an_unsupported_version(tmp_path, version):
    path = raw_save(tmp_path / "v.pt", payload(format_version=version))
    with pytest.raises(ModelError, match=r"field 'format_version'.*reads version 1"):
        load_checkpoint(path, architecture=ARCH, problem=PROBLEM)


def test_refuses_incomplete_or_unknown_metadata(tmp_path):
    meta = metadata().to_dict()
    del meta["problem"]
    path = raw_save(tmp_path / "m.pt", payload(metadata=meta))
    with pytest.raises(ModelError, match=r"field 'metadata'.*missing metadata keys \['problem'\]"):
        load_checkpoint(path, architecture=ARCH, problem=PROBLEM)
    path = raw_save(tmp_path / "m.pt", payload(metadata={**metadata().to_dict(), "colour": 1}))
    with pytest.raises(ModelError, match=r"unknown metadata keys \['colour'\]"):
        load_checkpoint(path, architecture=ARCH, problem=PROBLEM)
    path = raw_save(tmp_path / "m.pt",
                    payload(metadata={**metadata().to_dict(), "graph_fingerprint": 7}))
    with pytest.raises(ModelError, match=r"metadata\.graph_fingerprint"):
        load_checkpoint(path, architecture=ARCH, problem=PROBLEM)


def test_refuses_a_missing_file(tmp_path):
    with pytest.raises(ModelError, match=r"nowhere\.pt: checkpoint file not found"):
        load_checkpoint(str(tmp_path / "nowhere.pt"), architecture=ARCH, problem=PROBLEM)
    with pytest.raises(ModelError, match="not a file"):
        resolve_checkpoint(str(tmp_path))


def test_refuses_a_checkpoint_bound_to_another_graph(tmp_path, linear):
    bound = metadata(graph_fingerprint="a" * 64)
    check_graph_fingerprint(bound, "a" * 64, source="m.pt")
    check_graph_fingerprint(metadata(), "b" * 64, source="m.pt")  # not bound: any graph
    with pytest.raises(ModelError, match=r"m\.pt.*metadata\.graph_fingerprint.*bound to graph"):
        check_graph_fingerprint(bound, "b" * 64, source="m.pt")
    path = save_checkpoint(tmp_path / "bound.pt", linear, bound)
    model = model_factory(ARCH, PROBLEM, build_linear)(ModelOptions(checkpoint=str(path)))
    model.check_instance("a" * 64)
    with pytest.raises(ModelError, match=r"bound\.pt.*bound to graph aaaaaaaaaaaaaaaa"):
        model.check_instance("b" * 64)


def test_refuses_weights_that_do_not_fit(tmp_path, linear):
    def build_two_layers(inputs: int, outputs: int) -> torch.nn.Module:
        return torch.nn.Sequential(torch.nn.Linear(inputs, 4), torch.nn.Linear(4, outputs))

    path = save_checkpoint(tmp_path / "m.pt", linear, metadata())
    options = ModelOptions(checkpoint=str(path))
    with pytest.raises(ModelError, match=r"field 'state_dict'.*missing keys \[0\.weight, "
                                         r".*unexpected keys \[weight, bias\]"):
        model_factory(ARCH, PROBLEM, build_two_layers)(options)

    def build_wider(inputs: int, outputs: int) -> torch.nn.Module:
        return torch.nn.Linear(inputs + 1, outputs)

    with pytest.raises(ModelError, match=r"state_dict.*size mismatch for weight"):
        model_factory(ARCH, PROBLEM, build_wider)(options)

    def build_with_extra(inputs: int, outputs: int) -> torch.nn.Module:
        module = torch.nn.Linear(inputs, outputs)
        module.register_buffer("scale", torch.ones(1))
        return module

    with pytest.raises(ModelError, match=r"missing keys \[scale\]"):
        model_factory(ARCH, PROBLEM, build_with_extra)(options)
    lenient = ModelOptions(checkpoint=str(path), strict=False)
    model = model_factory(ARCH, PROBLEM, build_with_extra)(lenient)
    assert torch.equal(model.module.weight, linear.weight)


def test_refuses_hyperparameters_the_builder_does_not_take(tmp_path, linear):
    path = save_checkpoint(tmp_path / "m.pt", linear,
                           metadata(hyperparameters={"inputs": 3, "outputs": 2, "depth": 4}))
    with pytest.raises(ModelError, match=r"metadata\.hyperparameters.*depth"):
        model_factory(ARCH, PROBLEM, build_linear)(ModelOptions(checkpoint=str(path)))


@pytest.mark.parametrize("device", ["cuda", "cuda:0"])
def test_refuses_cuda_without_cuda(checkpoint, monkeypatch, device):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    factory = model_factory(ARCH, PROBLEM, build_linear)
    with pytest.raises(ModelError, match=f"'{device}' requested but this torch .* no CUDA"):
        factory(ModelOptions(checkpoint=str(checkpoint), device=device))
    with pytest.raises(ModelError, match="no CUDA"):
        load_checkpoint(checkpoint, architecture=ARCH, problem=PROBLEM, device=device)


def test_refuses_a_cuda_index_out_of_range(checkpoint, monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 1)
    with pytest.raises(ModelError, match="'cuda:3' requested but torch sees 1 CUDA"):
        load_checkpoint(checkpoint, architecture=ARCH, problem=PROBLEM, device="cuda:3")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_loads_on_cuda(checkpoint):
    model = model_factory(ARCH, PROBLEM, build_linear)(
        ModelOptions(checkpoint=str(checkpoint), device="cuda"))
    assert model.module.weight.device.type == "cuda"


def test_a_refusal_reaches_the_cli_as_one_line(tmp_path, capsys, monkeypatch):
    """A checkpoint refusal raised inside a command is printed on one line, exit 2
    (the CLI catches ManeuverError, which every refusal is)."""
    import types

    import maneuver
    from maneuver.cli.main import main
    from maneuver.specs import CommandSpec

    missing = tmp_path / "nowhere.pt"

    def run(args, host):
        load_checkpoint(missing, architecture=ARCH, problem=PROBLEM)
        return 0

    module = types.ModuleType("loader")
    module.maneuver_register_commands = maneuver.hookimpl(
        lambda: [CommandSpec(name="load-probe", run=run)],
        specname="maneuver_register_commands")
    import maneuver.cli.main as cli_main

    monkeypatch.setattr(cli_main, "build_plugin_host", lambda: maneuver.build_plugin_host(
        autoload=False, extra_plugins=[("loader", module)]))
    assert main(["load-probe"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nowhere.pt" in err[0] and err[0].startswith("maneuver: error:")
    with pytest.raises(ManeuverError):
        load_checkpoint(missing, architecture=ARCH, problem=PROBLEM)


# -- locations -------------------------------------------------------------------------

def test_relative_and_home_paths(tmp_path, monkeypatch, linear):
    save_checkpoint(tmp_path / "models" / "m.pt", linear, metadata())
    monkeypatch.chdir(tmp_path)
    load_checkpoint("models/m.pt", architecture=ARCH, problem=PROBLEM)
    monkeypatch.setenv("HOME", str(tmp_path))
    assert resolve_checkpoint("~/models/m.pt") == tmp_path / "models" / "m.pt"
    load_checkpoint("~/models/m.pt", architecture=ARCH, problem=PROBLEM)


def test_package_location(tmp_path, monkeypatch, linear):
    package = tmp_path / "ckpt_test_pkg" / "models"
    package.mkdir(parents=True)
    (package.parent / "__init__.py").write_text("")
    (package / "__init__.py").write_text("")
    save_checkpoint(package / "gcn-small.pt", linear, metadata())
    monkeypatch.syspath_prepend(str(tmp_path))
    location = "package:ckpt_test_pkg.models/gcn-small.pt"
    state, _ = load_checkpoint(location, architecture=ARCH, problem=PROBLEM)
    assert torch.equal(state["weight"], linear.weight.detach())
    model = model_factory(ARCH, PROBLEM, build_linear)(ModelOptions(checkpoint=location))
    assert model.location == location and not model.module.training
    with pytest.raises(ModelError, match=r"package:ckpt_test_pkg\.models/nope\.pt: package "
                                         r"'ckpt_test_pkg\.models' holds no file 'nope\.pt'"):
        load_checkpoint("package:ckpt_test_pkg.models/nope.pt", architecture=ARCH,
                        problem=PROBLEM)


def test_package_location_inside_a_zip(tmp_path, monkeypatch, linear):
    """As from a zipped wheel: the checkpoint is no file of the file system."""
    checkpoint = save_checkpoint(tmp_path / "gcn.pt", linear, metadata())
    archive = tmp_path / "bundle.zip"
    with zipfile.ZipFile(archive, "w") as bundle:
        bundle.writestr("ckpt_zip_pkg/__init__.py", "")
        bundle.write(checkpoint, "ckpt_zip_pkg/data/gcn.pt")
    os.unlink(checkpoint)
    monkeypatch.syspath_prepend(str(archive))
    state, meta = load_checkpoint("package:ckpt_zip_pkg/data/gcn.pt", architecture=ARCH,
                                  problem=PROBLEM)
    assert meta.architecture == ARCH and torch.equal(state["bias"], linear.bias.detach())


@pytest.mark.parametrize("location, match", [
    ("package:no_such_pkg_xyz/m.pt", "package 'no_such_pkg_xyz' is not installed"),
    ("package:maneuver", "expected 'package:<dotted.package>/<file>'"),
    ("package:maneuver/../setup.py", "no '..'"),
    ("package:maneuver.errors/m.pt", "cannot read files of package 'maneuver.errors'"),
])
def test_bad_package_locations(location, match):
    with pytest.raises(ModelError, match=match) as info:
        resolve_checkpoint(location)
    assert str(info.value).startswith(location)


def test_refuses_a_malformed_device(checkpoint):
    with pytest.raises(ModelError, match=r"field 'device': expected 'cpu', 'cuda' or 'cuda:N' "
                                         r"\(got 'gpu'\)"):
        load_checkpoint(checkpoint, architecture=ARCH, problem=PROBLEM, device="gpu")
