"""The HiGHS backend: bulk building, LP and MIP solves, rows between solves, limits."""

from __future__ import annotations

import numpy as np
import pytest

from maneuver.budget import Budget
from maneuver.plugins.backends import highs
from maneuver.plugins.backends.highs import HighsModel, MilpStatus


def _knapsack() -> HighsModel:
    model = HighsModel()
    model.add_variables(3, cost=[-1.0, -2.0, -3.0], upper=1.5, integer=True)
    model.add_rows(-np.inf, [2.5], [0], [0, 1, 2], [1.0, 1.0, 1.0])
    return model


def test_available_and_requirements() -> None:
    assert highs.AVAILABLE
    assert highs.REQUIRED_MODULES == ("highspy",)
    highs.require()


def test_lp_then_mip_then_added_rows() -> None:
    model = _knapsack()
    relaxed = model.solve(Budget(5).start(), relax=True)
    assert relaxed.status is MilpStatus.OPTIMAL
    assert relaxed.objective == pytest.approx(-6.5)
    assert relaxed.bound == pytest.approx(-6.5)
    assert relaxed.reduced_costs is not None and relaxed.reduced_costs.shape == (3,)
    integer = model.solve(Budget(5).start())
    assert integer.status is MilpStatus.OPTIMAL
    assert integer.objective == pytest.approx(-5.0)
    assert integer.bound == pytest.approx(-5.0)
    assert np.allclose(integer.values, [0, 1, 1])
    rows = model.add_rows(-np.inf, [0.5], [0], [2], [1.0])
    assert rows.tolist() == [1]
    again = model.solve(Budget(5).start())
    assert again.objective == pytest.approx(-3.0)
    assert model.num_rows == 2 and model.num_variables == 3


def test_csr_with_trailing_total_and_lists() -> None:
    model = HighsModel()
    columns = model.add_variables(2, cost=[1.0, 1.0])
    assert columns.tolist() == [0, 1]
    model.add_rows([1.0, 1.0], np.inf, [0, 1, 2], [0, 1], [1.0, 1.0])
    model.add_rows_from_lists([([0, 1], [1.0, 1.0])], 3.0, np.inf)
    solution = model.solve()
    assert solution.objective == pytest.approx(3.0)


def test_infeasible_and_bounds() -> None:
    model = HighsModel()
    model.add_variables(1, cost=1.0, upper=1.0, integer=True)
    model.add_rows(2.0, np.inf, [0], [0], [1.0])
    solution = model.solve(Budget(5).start())
    assert solution.status is MilpStatus.INFEASIBLE
    assert solution.values is None and solution.bound == np.inf
    model.set_bounds([0], 0.0, 3.0)
    assert model.solve().objective == pytest.approx(2.0)


def test_expired_deadline_does_not_raise() -> None:
    model = _knapsack()
    deadline = Budget(1e-9).start()
    solution = model.solve(deadline)
    assert solution.status is MilpStatus.TIME_LIMIT
    assert not solution.has_solution


def test_unknown_option_is_an_error() -> None:
    with pytest.raises(ValueError, match="no_such_option"):
        HighsModel(options={"no_such_option": 1})
