"""Result JSON round trip, budgets and deadlines."""

from __future__ import annotations

import json
import math
import time

import pytest

from maneuver.budget import Budget, Deadline
from maneuver.result import ParetoPoint, Result, Status
from maneuver.testing import check_result_roundtrip


def test_result_roundtrip_keeps_everything():
    result = Result(Status.FEASIBLE, {"path": [1, "a", 3], "order": ["a"]}, 12.5, 10.0,
                    {"nodes": 7, "lp_seconds": 0.25, "bound_at_start": math.inf}, "bnb", "m")
    check_result_roundtrip(result)
    again = Result.from_json(result.to_json())
    assert again.stats["bound_at_start"] == math.inf
    assert again.gap == pytest.approx(2.5 / 12.5)
    assert again.status is Status.FEASIBLE


def test_multi_objective_result_roundtrip_keeps_the_scalar_view():
    pareto = [ParetoPoint({"distance": 12.0, "risk": 0.4}, {"path": [1, 2, 3]}),
              ParetoPoint({"distance": 15.5, "risk": math.inf}, {"path": [1, 4, 3]})]
    result = Result(Status.OPTIMAL, {"path": [1, 2, 3]}, 12.0, 12.0,
                    objectives={"distance": 12.0, "risk": 0.4}, pareto=pareto)
    check_result_roundtrip(result)
    data = json.loads(result.to_json())
    assert data["objective"] == 12.0 and data["gap"] == 0.0
    assert data["objectives"] == {"distance": 12.0, "risk": 0.4}
    assert data["pareto"][1]["objectives"]["risk"] == "inf"
    again = Result.from_json(result.to_json())
    assert again.pareto == pareto and again.objectives == result.objectives
    assert again.pareto[1].objectives["risk"] == math.inf


def test_single_objective_json_is_unchanged():
    data = json.loads(Result(Status.OPTIMAL, {"path": [1]}, 3.0, 3.0).to_json())
    assert set(data) == {"status", "objective", "bound", "gap", "solution", "stats", "solver",
                         "message"}
    assert Result.from_dict(data).pareto is None


def test_a_problem_status_survives_json_and_generic_ones_come_back_as_status():
    assert Result.from_json(Result("controllable").to_json()).status == "controllable"
    assert Result.from_json(Result(Status.UNKNOWN).to_json()).status is Status.UNKNOWN
    with pytest.raises(ValueError, match="status"):
        Result.from_dict({"status": ""})


def test_gap_is_none_without_bound():
    assert Result(Status.UNKNOWN).gap is None
    assert Result(Status.OPTIMAL, objective=5.0, bound=5.0).gap == 0.0


def test_infinite_objective_is_encoded():
    result = Result(Status.INFEASIBLE, objective=math.inf)
    assert '"objective": "inf"' in result.to_json()
    assert Result.from_json(result.to_json()).objective == math.inf


@pytest.mark.parametrize("kwargs", [{"time_limit": 0}, {"time_limit": -1},
                                    {"time_limit": math.inf}, {"node_limit": 0},
                                    {"node_limit": 1.5}])
def test_bad_budgets_are_refused(kwargs):
    with pytest.raises(ValueError):
        Budget(**kwargs)


def test_deadline_expires():
    deadline = Budget(time_limit=0.01, node_limit=5).start()
    assert not deadline.nodes_exhausted(4) and deadline.nodes_exhausted(5)
    time.sleep(0.02)
    assert deadline.expired() and deadline.remaining() == 0.0
    unlimited = Deadline()
    assert not unlimited.expired() and unlimited.remaining() == math.inf
