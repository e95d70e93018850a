"""``maneuver train feasibility`` and the plugin's registration (thesis §5.2.1-5.2.2)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

import maneuver.cli.main as cli
from maneuver.specs import ProblemSpec, TrainerSpec

HEAVY = ("numpy", "scipy", "networkx", "torch")


@pytest.fixture
def run_cli(mc_host, monkeypatch):
    monkeypatch.setattr(cli, "build_plugin_host", lambda **kw: mc_host)
    return cli.main


def test_the_problem_trainer_and_model_are_registered(mc_host):
    problem = mc_host.registry.get(ProblemSpec, "multicriteria")
    assert problem.depends_on == ("itinerary",)
    assert problem.stacks_package == "maneuver.problems.multicriteria.stacks"
    trainer = mc_host.registry.get(TrainerSpec, "feasibility")
    assert trainer.extra == "learn"
    names = [e.spec.name for e in mc_host.registry.entries("model")]
    assert "feasibility_mlp" in names


def test_registering_the_plugin_imports_nothing_heavy():
    probe = (
        "import json, sys\n"
        "import maneuver.problems.multicriteria.plugin as p\n"
        "specs = [*p.maneuver_register_problems(), *p.maneuver_register_models(),\n"
        "         *p.maneuver_register_trainers()]\n"
        f"heavy = sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r}))\n"
        "print(json.dumps({'specs': len(specs), 'heavy': heavy}))\n")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          timeout=120, check=True)
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report == {"specs": 3, "heavy": []}


def test_train_feasibility_writes_a_loadable_checkpoint(run_cli, tmp_path, capsys):
    pytest.importorskip("torch", reason="needs the 'learn' extra")
    from maneuver.problems.multicriteria.learning.networks import load_feasibility_checkpoint

    out = tmp_path / "models" / "f.pt"
    arguments = ["train", "feasibility", "--nodes", "30", "--batches", "3",
                 "--missions-per-batch", "10", "--max-epochs", "2", "--hidden", "8,8,4",
                 "--data-dir", str(tmp_path / "data"), "--out", str(out)]
    assert run_cli(arguments) == 0
    captured = capsys.readouterr()
    assert "mlp-feasibility: validation accuracy" in captured.out
    assert "logreg-feasibility: validation accuracy" in captured.out
    assert "feasibility data (batches)" in captured.err and "MLP epoch 2/2" in captured.err
    module = load_feasibility_checkpoint(out)
    assert module.features == ("rain", "fog", "wind", "max_slope", "distance")
    assert out.with_name("f.logreg.pt").is_file() and out.with_name("f.resume.pt").is_file()
    # a rerun reuses the data and --resume continues the training
    assert run_cli([*arguments[:-4], "--max-epochs", "3", "--data-dir",
                    str(tmp_path / "data"), "--out", str(out), "--resume"]) == 0
    captured = capsys.readouterr()
    assert "(all reused)" in captured.out and "resumed after epoch 2" in captured.out


@pytest.mark.parametrize(("arguments", "expected"), [
    (["--dropout", "1.5"], "field '--dropout': expected a drop rate"),
    (["--hidden", "8,8"], "field '--hidden': expected three positive widths"),
    (["--batches", "0"], "field '--batches': expected a positive integer"),
    (["--graph", "missing.json"], "field '--graph': no such terrain file"),
    (["--device", "tpu"], "--device: field 'device': expected 'cpu', 'cuda' or 'cuda:N'"),
])
def test_bad_options_are_one_line_and_exit_2(run_cli, tmp_path, capsys, arguments, expected):
    pytest.importorskip("torch", reason="needs the 'learn' extra")
    code = run_cli(["train", "feasibility", "--data-dir", str(tmp_path / "d"), "--out",
                    str(tmp_path / "f.pt"), *arguments])
    err = capsys.readouterr().err
    assert code == 2 and expected in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "d").exists()


def test_a_terrain_file_lacking_slopes_is_one_line_and_exit_2(run_cli, tmp_path, capsys):
    pytest.importorskip("torch", reason="needs the 'learn' extra")
    graph = tmp_path / "t.json"
    graph.write_text(json.dumps({"nodes": [{"id": 1}, {"id": 2}],
                                 "edges": [{"source": 1, "target": 2, "weight": 3}]}))
    code = run_cli(["train", "feasibility", "--graph", str(graph), "--data-dir",
                    str(tmp_path / "d"), "--out", str(tmp_path / "f.pt")])
    err = capsys.readouterr().err
    assert code == 2 and "edges[0].max_slope': missing field" in err
    assert len(err.strip().splitlines()) == 1
