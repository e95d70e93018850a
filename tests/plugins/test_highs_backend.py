"""What only the HiGHS backend promises (the interface itself: test_milp_backends.py)."""

from __future__ import annotations

import numpy as np
import pytest

from maneuver.budget import Budget
from maneuver.plugins.backends import highs, milp
from maneuver.plugins.backends.components import highs_backend
from maneuver.plugins.backends.highs import HighsBackend, HighsModel, HighsOptions, MilpStatus


def _knapsack() -> HighsModel:
    model = HighsModel()
    model.add_variables(3, cost=[-1.0, -2.0, -3.0], upper=1.5, integer=True)
    model.add_rows(-np.inf, [2.5], [0], [0, 1, 2], [1.0, 1.0, 1.0])
    return model


def test_available_and_requirements() -> None:
    assert highs.AVAILABLE
    assert highs.REQUIRED_MODULES == ("highspy",)
    highs.require()


def test_status_and_solution_are_the_interface_types() -> None:
    assert highs.MilpStatus is milp.MilpStatus
    assert highs.MilpSolution is milp.MilpSolution


def test_factory_builds_the_backend_object() -> None:
    backend = highs_backend(HighsOptions())
    assert isinstance(backend, HighsBackend)
    assert backend.name == "highs"
    assert backend.capabilities == (milp.MILP, milp.LP_DUALS)
    assert isinstance(backend.new_model(), HighsModel)


def test_lp_duals_then_mip_statistics() -> None:
    model = _knapsack()
    relaxed = model.solve(Budget(5).start(), relax=True)
    assert relaxed.reduced_costs is not None and relaxed.reduced_costs.shape == (3,)
    assert relaxed.row_duals is not None and relaxed.row_duals.shape == (1,)
    integer = model.solve(Budget(5).start())
    assert integer.status is MilpStatus.OPTIMAL
    assert integer.reduced_costs is None  # duals come from LP solves only
    assert {"simplex_iterations", "mip_nodes", "highs_status"} <= set(integer.stats)


def test_unknown_option_is_an_error() -> None:
    with pytest.raises(ValueError, match="no_such_option"):
        HighsModel(options={"no_such_option": 1})


def test_an_lp_after_a_timed_out_mip_gets_its_own_time() -> None:
    """HiGHS 1.16 measures the first run after a MIP on a clock that still counts the
    MIP: an LP of milliseconds given 0.5 s after a 1 s MIP would stop at once with
    ``time limit``."""
    rng = np.random.default_rng(0)
    model = HighsBackend().new_model()
    count = 300
    model.add_variables(count, cost=rng.random(count), lower=0.0, upper=1.0, integer=True)
    for _ in range(150):  # a set cover hard enough not to finish within the MIP's second
        columns = rng.choice(count, 20, replace=False)
        model.add_rows(1.0, np.inf, np.array([0]), columns, rng.random(20))
    mip = model.solve(Budget(time_limit=1.0).start())
    if mip.status != MilpStatus.TIME_LIMIT:
        pytest.skip("the MIP finished within its second on this machine")
    relaxed = model.solve(Budget(time_limit=0.5).start(), relax=True)
    assert relaxed.status == MilpStatus.OPTIMAL
