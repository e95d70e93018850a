"""A real third-party distribution extends every point a plugin author needs.

``tests/framework/third_party/fieldkit`` is installed with pip (into a temporary
folder put on ``sys.path``) and found through its entry point, like any package a
user installs.  It registers a MILP backend, a bound, a model with a model-guided
heuristic, and an executor; each is selected from a TOML stack and solves.
"""

from __future__ import annotations

import importlib
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from maneuver.errors import ConfigError, ModelError
from maneuver.plugin_host import build_plugin_host
from maneuver.plugins.learning import CheckpointMetadata, save_checkpoint
from maneuver.problems.itinerary import generators
from maneuver.result import Status
from maneuver.stack import load_stack
from maneuver.testing import assert_same_optimum, needs_extra

SOURCE = Path(__file__).parent / "third_party" / "fieldkit"


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """pip-install the package (with a scorer checkpoint shipped inside it)."""
    work = tmp_path_factory.mktemp("fieldkit")
    package = work / "src"
    shutil.copytree(SOURCE, package, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info",
                                                                   "build"))
    try:
        import torch
    except ImportError:  # the model tests skip; the others do not need a checkpoint
        torch = None
    if torch is not None:
        scorer = torch.nn.Linear(2, 1)
        with torch.no_grad():  # score = cost from the start: nearest-to-start first
            scorer.weight.copy_(torch.tensor([[1.0, 0.0]]))
            scorer.bias.zero_()
        save_checkpoint(package / "maneuver_fieldkit" / "scorer.pt", scorer,
                        CheckpointMetadata(architecture="fieldkit-scorer", problem="itinerary",
                                           hyperparameters={"features": 2}))
    site = work / "site"
    done = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                           "--no-build-isolation", "--no-index", "--target", str(site),
                           str(package)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    sys.path.insert(0, str(site))
    importlib.invalidate_caches()
    try:
        yield work
    finally:
        sys.path.remove(str(site))
        for name in [m for m in sys.modules if m.startswith("maneuver_fieldkit")]:
            del sys.modules[name]


@pytest.fixture(scope="module")
def host(installed):
    host = build_plugin_host(autoload=True, strict=True)
    assert not host.errors
    return host


def write_stack(folder: Path, name: str, text: str) -> Path:
    path = folder / f"{name}.toml"
    path.write_text('problem = "itinerary"\n' + text)
    return path


def missions(count: int, k: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        graph = generators.terrain_graph(16, seed=int(rng.integers(1 << 30)))
        yield generators.uniform_instances(graph, 1, k, seed=int(rng.integers(1 << 30)))[0]


def test_every_component_comes_from_the_distribution(host):
    for kind, name in (("backend", "scipy_milp"), ("bound", "cheapest_entry"),
                       ("model", "fieldkit_scorer"), ("heuristic", "scored_order"),
                       ("executor", "threads")):
        entry = host.registry.registered(kind, name)
        assert (entry.plugin, entry.distribution) == ("fieldkit", "maneuver-fieldkit"), kind


def test_the_flow_model_runs_on_the_third_party_milp_backend(host, installed):
    stack = load_stack(write_stack(installed, "flow-scipy",
                                   '[solver]\nname = "flow"\n[backend]\nname = "scipy_milp"\n'),
                       host=host)
    reference = load_stack("itinerary/dp", host=host)
    for mission in missions(4, 5, seed=1):
        result = stack.solve(mission)
        assert result.status is Status.OPTIMAL, result.message
        assert result.stats["backend"] == "scipy_milp"
        assert_same_optimum({"scipy_milp": result.objective,
                             "dp": reference.solve(mission).objective})


def test_a_solver_needing_lp_duals_refuses_that_backend(host, installed):
    path = write_stack(installed, "closure-scipy",
                       '[solver]\nname = "closure_milp"\n[backend]\nname = "scipy_milp"\n')
    with pytest.raises(ConfigError, match="lacks lp_duals"):
        load_stack(path, host=host)


def test_branch_and_bound_uses_the_third_party_bound(host, installed):
    stack = load_stack(write_stack(installed, "bnb-entry",
                                   '[solver]\nname = "bnb"\n[bound]\nname = "cheapest_entry"\n'),
                       host=host)
    plain = load_stack(write_stack(installed, "bnb-none", '[solver]\nname = "bnb"\n'),
                       host=host)
    reference = load_stack("itinerary/dp", host=host)
    for mission in missions(4, 7, seed=2):
        bounded, unbounded = stack.solve(mission), plain.solve(mission)
        assert bounded.stats["bound_name"] == "cheapest_entry"
        assert bounded.stats["nodes"] < unbounded.stats["nodes"]
        assert_same_optimum({"bound": bounded.objective, "none": unbounded.objective,
                             "dp": reference.solve(mission).objective})


def guided_stack(folder: Path, checkpoint: str) -> str:
    return ('[solver]\nname = "bnb"\n[bound]\nname = "zeta"\n'
            f'[model]\nname = "fieldkit_scorer"\ncheckpoint = "{checkpoint}"\n'
            '[[heuristics]]\nname = "scored_order"\n')


def test_the_model_guided_heuristic_gets_the_shipped_checkpoint(host, installed):
    needs_extra("torch", "learn")
    path = write_stack(installed, "guided",
                       guided_stack(installed, "package:maneuver_fieldkit/scorer.pt"))
    stack = load_stack(path, host=host)
    (heuristic,) = stack.components.heuristics
    assert heuristic.model is stack.components.model
    assert heuristic.model.metadata.architecture == "fieldkit-scorer"
    reference = load_stack("itinerary/dp", host=host)
    for mission in missions(3, 6, seed=3):
        result = stack.solve(mission)
        prepared_order = heuristic.prepare(_prepared(mission)).order
        costs = _prepared(mission).costs
        by_start = tuple(int(t) + 1 for t in np.argsort(costs[0, 1:-1], kind="stable"))
        assert prepared_order == by_start  # the weights of the checkpoint decide the order
        assert result.stats["initial_upper_bound"] is not None
        assert_same_optimum({"guided": result.objective,
                             "dp": reference.solve(mission).objective})


def _prepared(mission):
    from maneuver.problems.itinerary.paths.prepared import prepare

    return prepare(mission)


def test_a_checkpoint_of_another_architecture_is_refused(host, installed):
    torch = needs_extra("torch", "learn")
    other = installed / "other.pt"
    save_checkpoint(other, torch.nn.Linear(2, 1), CheckpointMetadata(
        architecture="some-gcn", problem="itinerary", hyperparameters={"features": 2}))
    path = write_stack(installed, "guided-other", guided_stack(installed, str(other)))
    with pytest.raises(ModelError) as info:
        load_stack(path, host=host)
    assert "other.pt" in str(info.value) and "architecture" in str(info.value)


def test_a_checkpoint_bound_to_another_terrain_is_refused_on_this_one(host, installed):
    torch = needs_extra("torch", "learn")
    bound = installed / "bound.pt"
    save_checkpoint(bound, torch.nn.Linear(2, 1), CheckpointMetadata(
        architecture="fieldkit-scorer", problem="itinerary", hyperparameters={"features": 2},
        graph_fingerprint=generators.terrain_graph(12, seed=99).fingerprint()))
    stack = load_stack(write_stack(installed, "guided-bound", guided_stack(installed, str(bound))),
                       host=host)
    mission = next(missions(1, 5, seed=5))
    with pytest.raises(ModelError) as info:
        stack.solve(mission)
    assert "bound.pt" in str(info.value) and "graph_fingerprint" in str(info.value)


def test_batch_solves_run_on_the_third_party_executor(host, installed):
    from maneuver_fieldkit.threads import ThreadExecutor

    path = write_stack(installed, "dp-threads",
                       '[solver]\nname = "dp"\n[executor]\nname = "threads"\nworkers = 2\n')
    stack = load_stack(path, host=host)
    batch = list(missions(5, 6, seed=4))
    ThreadExecutor.runs = 0
    results = dict(stack.solve_many(batch))
    assert ThreadExecutor.runs == 1
    inline = load_stack("itinerary/dp", host=host)
    assert sorted(results) == list(range(5))
    for index, mission in enumerate(batch):
        assert results[index].objective == inline.solve(mission).objective


def test_the_cli_chooses_the_third_party_executor(host):
    import argparse

    from maneuver_fieldkit.threads import ThreadExecutor

    from maneuver.executors import add_executor_arguments, executor_from_args

    parser = argparse.ArgumentParser()
    add_executor_arguments(parser)
    args = parser.parse_args(["--executor", "threads", "--executor-option", "workers=3"])
    executor = executor_from_args(args, host)
    assert isinstance(executor, ThreadExecutor) and executor.options.workers == 3
    assert executor.map(abs, [-1, -2, 3]) == [1, 2, 3]
