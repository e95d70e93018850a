"""The feasibility model as the planners meet it: PCO reporting the model's expected
interventions, stacks whose [model] does not fit their solver's probabilities, and a
checkpoint whose outputs are not finite numbers (refused before any MILP)."""

from __future__ import annotations

import pytest

from maneuver.budget import Budget
from maneuver.config import parse_stack_text
from maneuver.errors import ConfigError
from maneuver.problems.multicriteria.criteria import model_probabilities, walk_criteria
from maneuver.problems.multicriteria.model import MulticriteriaMission
from maneuver.problems.multicriteria.terrain import generate_terrain
from maneuver.problems.multicriteria.weather import Weather
from maneuver.stack import Stack

SHIPPED = "package:maneuver.problems.multicriteria.learning/feasibility-mlp.pt"


def _mission() -> MulticriteriaMission:
    terrain = generate_terrain(8, 0, side=2000)
    ids = terrain.graph.node_ids
    return MulticriteriaMission.create(terrain, Weather(8, 7, 8), ids[0], ids[1],
                                       [ids[3], ids[5]])


def _stack(host, solver: str, probabilities: str | None, checkpoint: str | None) -> Stack:
    lines = ['problem = "multicriteria"', "[solver]", f'name = "{solver}"']
    if probabilities is not None:
        lines.append(f'probabilities = "{probabilities}"')
    if checkpoint is not None:
        lines += ["[model]", 'name = "feasibility_mlp"', f'checkpoint = "{checkpoint}"']
    return Stack(parse_stack_text("\n".join(lines) + "\n", "s.toml"), host)


def test_pco_reports_the_models_expected_interventions(mc_host):
    pytest.importorskip("torch", reason="needs the 'learn' extra")
    stack = _stack(mc_host, "pco", "model", SHIPPED)
    instance = _mission()
    result = stack.solve(instance, Budget(time_limit=60))
    assert result.status == "optimal"
    assert result.stats["probabilities"] == "model"
    simulated = _stack(mc_host, "pco", None, None).solve(instance, Budget(time_limit=60))
    assert result.objective == pytest.approx(simulated.objective)  # the same distance
    index = instance.terrain.graph.index
    walk = [index[v] for v in result.solution["path"]]
    predicted = model_probabilities(instance, stack.components.model)
    _, interventions = walk_criteria(instance, walk, predicted)
    assert result.objectives["expected_interventions"] == pytest.approx(interventions)


def test_pco_asking_for_the_model_without_one_says_how_to_get_one(mc_host):
    with pytest.raises(ConfigError, match="maneuver train feasibility"):
        _stack(mc_host, "pco", "model", None)


@pytest.mark.parametrize("solver", ["pco", "pcmco", "pareto"])
def test_a_model_the_simulator_probabilities_do_not_use_is_refused(mc_host, solver):
    pytest.importorskip("torch", reason="needs the 'learn' extra")
    with pytest.raises(ConfigError, match=r"uses no \[model\]"):
        _stack(mc_host, solver, "simulator", SHIPPED)


def _damaged_checkpoint(host, path, name: str, value: float) -> str:
    """The shipped checkpoint with every entry of the tensor ``name`` set to ``value``,
    written at ``path``."""
    import copy

    from maneuver.plugins.learning.checkpoints import save_checkpoint

    model = _stack(host, "pco", "model", SHIPPED).components.model
    state = copy.deepcopy(model.module.state_dict())
    state[name].fill_(value)
    save_checkpoint(path, state, model.metadata)
    return str(path)


def test_a_checkpoint_with_nan_weights_is_refused_on_one_line(mc_host, run_cli, tmp_path,
                                                              capsys):
    pytest.importorskip("torch", reason="needs the 'learn' extra")
    import json

    checkpoint = _damaged_checkpoint(mc_host, tmp_path / "nan.pt", "body.0.weight",
                                     float("nan"))
    (tmp_path / "stack.toml").write_text(
        'problem = "multicriteria"\n[solver]\nname = "pcmco"\n'
        f'[model]\nname = "feasibility_mlp"\ncheckpoint = {json.dumps(checkpoint)}\n')
    mission = {"terrain": {"generate": {"nodes": 15, "seed": 0, "side": 3000}},
               "weather": {"rain": 8, "fog": 7, "wind": 8}, "start": 0, "dest": 5,
               "mandatory": [3, 9]}
    (tmp_path / "m.json").write_text(json.dumps(mission))
    code = run_cli(["solve", str(tmp_path / "m.json"), "--stack",
                    str(tmp_path / "stack.toml"), "--time-limit", "5"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1
    assert "nan.pt" in err and "weights.body.0.weight" in err and "NaN" in err


def test_non_finite_predictions_are_refused_before_any_milp(mc_host, tmp_path):
    """Finite weights can still overflow to NaN: the predictions are checked too."""
    pytest.importorskip("torch", reason="needs the 'learn' extra")
    from maneuver.errors import ModelError

    checkpoint = _damaged_checkpoint(mc_host, tmp_path / "huge.pt", "body.0.weight", 3e38)
    stack = _stack(mc_host, "pcmco", "model", checkpoint)  # the weights are finite
    built = []
    inner = stack.solver.backend

    class Counting:
        name, capabilities = inner.name, inner.capabilities

        def new_model(self):
            built.append(1)
            return inner.new_model()

    stack.solver.backend = Counting()
    with pytest.raises(ModelError, match=r"huge\.pt.*non-finite crossing probabilities"):
        stack.solve(_mission(), Budget(time_limit=5))
    assert not built  # no MILP was ever built


def test_the_planner_refuses_non_finite_arc_costs(mc_host, mc_stack):
    import numpy as np

    from maneuver.errors import InputError
    from maneuver.problems.multicriteria.solvers.planning import FlowPlanner

    instance = _mission()
    probability = np.full(instance.terrain.graph.m, 0.5)
    probability[2] = np.inf
    backend = mc_stack("pco").solver.backend
    with pytest.raises(InputError, match="expected_interventions"):
        FlowPlanner(instance, probability, backend)
