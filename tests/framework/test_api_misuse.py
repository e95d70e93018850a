"""Misuse of the Python API gives ManeuverError subclasses with one-line messages,
and a Result's JSON is always valid JSON."""

from __future__ import annotations

import json
import math
import sys

import pytest

import maneuver
from maneuver import Budget, ConfigError, InputError, ManeuverError, Result, Status
from maneuver.plugin_host import build_plugin_host
from maneuver.stack import load_stack

sys.path.insert(0, __file__.rsplit("/", 1)[0])
import toy_plugin


def _one_line(error: BaseException) -> str:
    text = str(error)
    assert "\n" not in text and text
    return text


@pytest.fixture(scope="module")
def toy_stack(tmp_path_factory):
    host = build_plugin_host(autoload=False, extra_plugins=[("toy", toy_plugin)])
    stack_file = tmp_path_factory.mktemp("stack") / "toy.toml"
    stack_file.write_text('problem = "toy"\n[solver]\nname = "toy_exhaustive"\n')
    return load_stack(stack_file, host=host)


@pytest.mark.parametrize("kwargs", [
    {"budget": 5}, {"budget": {"time_limit": 5}}, {"host": "not a host"},
])
def test_load_stack_refuses_arguments_of_the_wrong_type(pm, kwargs):
    kwargs = {"host": pm, **kwargs}
    with pytest.raises(ConfigError) as info:
        load_stack("itinerary", **kwargs)
    assert isinstance(info.value, TypeError)
    _one_line(info.value)


@pytest.mark.parametrize("name", [5, None, "", ["itinerary"]])
def test_load_stack_refuses_a_name_that_is_no_name(pm, name):
    with pytest.raises(ConfigError, match="stack name"):
        load_stack(name, host=pm)


def test_load_stack_without_a_name_is_python_s_own_error():
    with pytest.raises(TypeError):
        maneuver.load_stack(budget=5)  # type: ignore[call-arg]


def test_solve_refuses_a_budget_that_is_no_budget(toy_stack):
    instance = toy_plugin.ToyInstance(((1.0, 2.0),))
    for budget in (5, 2.5, "5", {"time_limit": 5}):
        with pytest.raises(ConfigError, match=r"Budget\(time_limit=5\)") as info:
            toy_stack.solve(instance, budget)
        _one_line(info.value)
    with pytest.raises(ConfigError):
        list(toy_stack.solve_many([instance], 5))
    assert toy_stack.solve(instance, Budget(time_limit=5)).status is Status.OPTIMAL


@pytest.mark.parametrize("kwargs", [
    {"time_limit": True}, {"time_limit": False}, {"node_limit": True},
    {"time_limit": "3"}, {"time_limit": math.nan}, {"node_limit": 2.0},
])
def test_budget_refuses_nonsense(kwargs):
    with pytest.raises(ConfigError) as info:
        Budget(**kwargs)
    assert isinstance(info.value, ValueError)
    assert next(iter(kwargs)) in _one_line(info.value)


def test_a_bare_result_serializes():
    data = json.loads(Result("optimal").to_json())
    assert data["status"] == "optimal" and data["objective"] is None
    assert Result.from_json(Result("optimal").to_json()) == Result(Status.OPTIMAL)


@pytest.mark.parametrize("text, field", [
    ("{}", "status"),
    ('{"status": 3}', "status"),
    ('{"status": "optimal", "objective": NaN}', None),
    ('{"status": "optimal", "bound": Infinity}', None),
    ('{"status": "optimal", "objective": [1]}', "objective"),
    ('{"status": "optimal", "objective": true}', "objective"),
    ('{"status": "optimal", "objective": "big"}', "objective"),
    ('{"status": "optimal", "stats": 3}', "stats"),
    ('{"status": "optimal", "solution": [1]}', "solution"),
    ('{"status": "optimal", "objectives": {"d": [1]}}', "objectives.d"),
    ('{"status": "optimal", "pareto": [3]}', "pareto"),
    ("[]", None),
    ("not json", None),
    ("[" * 100000, None),
])
def test_from_json_refuses_bad_results(text, field):
    with pytest.raises(InputError) as info:
        Result.from_json(text)
    assert isinstance(info.value, ValueError) and isinstance(info.value, ManeuverError)
    message = _one_line(info.value)
    if field:
        assert f"field '{field}'" in message


def test_from_json_refuses_what_is_not_text():
    with pytest.raises(InputError):
        Result.from_json(None)  # type: ignore[arg-type]


def test_to_json_is_always_valid_json_and_round_trips():
    result = Result(Status.FEASIBLE, {"path": [1, 2], "costs": [math.inf]}, 3.0, -math.inf,
                    stats={"nested": {"values": [math.inf, -math.inf, math.nan]},
                           "top": math.inf, "count": 3},
                    objectives={"distance": math.inf},
                    pareto=[maneuver.ParetoPoint({"distance": math.nan}, {"x": [math.inf]})])
    text = result.to_json()
    json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert "Infinity" not in text and "NaN" not in text
    back = Result.from_json(text)
    assert back.stats["nested"]["values"][:2] == [math.inf, -math.inf]
    assert math.isnan(back.stats["nested"]["values"][2])
    assert back.stats["top"] == math.inf and back.stats["count"] == 3
    assert back.bound == -math.inf and back.objectives == {"distance": math.inf}
    assert math.isnan(back.pareto[0].objectives["distance"])
    assert Result.from_json(result.to_json(indent=2)).objective == 3.0


def test_to_json_takes_numpy_scalars():
    numpy = pytest.importorskip("numpy")
    result = Result(Status.OPTIMAL, stats={"a": numpy.float32("inf"), "b": numpy.int64(3)})
    data = json.loads(result.to_json())
    assert data["stats"] == {"a": "inf", "b": 3}
