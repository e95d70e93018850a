"""Conformance kit of the MILP backend interface (:mod:`maneuver.plugins.backends.milp`).

Run over every registered backend with capability ``milp`` (the list comes from the
registry, not from a hand-kept list): same optima as brute force on small MILPs, the
LP relaxation bound, a time-out on an expired deadline, infeasibility, cutoffs, and
the cut loop (rows added between solves).  Backends with ``lp_duals`` must give the
reduced costs and row duals HiGHS gives, in the documented sign convention.  A third
party's backend serves the flow model through a stack, and a solver needing
``lp_duals`` refuses it when the stack is built.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from maneuver.budget import Budget
from maneuver.config import parse_stack_text
from maneuver.errors import ConfigError
from maneuver.hookspecs import hookimpl
from maneuver.plugins.backends.highs import HighsModel
from maneuver.plugins.backends.milp import (
    LP_DUALS,
    MILP,
    MilpBackend,
    MilpModel,
    MilpStatus,
)
from maneuver.specs import BackendSpec
from maneuver.stack import Stack, load_stack
from maneuver.testing import plugin_host_for_tests


def _milp_backend_specs() -> list[BackendSpec]:
    specs = [entry.spec for entry in plugin_host_for_tests().registry.entries("backend")
             if MILP in entry.spec.capabilities]
    return sorted(specs, key=lambda spec: spec.name)


SPECS = _milp_backend_specs()
DUAL_SPECS = [spec for spec in SPECS if LP_DUALS in spec.capabilities]


def _backend(spec: BackendSpec) -> MilpBackend:
    if not spec.available:
        pytest.skip(f"backend {spec.name!r} needs the {spec.extra!r} extra: "
                    f"pip install 'maneuver[{spec.extra}]'")
    return spec.factory(spec.config())


@pytest.fixture(params=SPECS, ids=[spec.name for spec in SPECS])
def spec(request) -> BackendSpec:
    return request.param


@pytest.fixture
def backend(spec) -> MilpBackend:
    return _backend(spec)


def _knapsack(model: MilpModel) -> MilpModel:
    model.add_variables(3, cost=[-1.0, -2.0, -3.0], upper=1.5, integer=True)
    model.add_rows(-np.inf, [2.5], [0], [0, 1, 2], [1.0, 1.0, 1.0])
    return model


def test_the_builtin_milp_backends_are_registered() -> None:
    assert {"highs", "cvxpy"} <= {spec.name for spec in SPECS}
    assert "highs" in {spec.name for spec in DUAL_SPECS}


def test_backend_object_follows_the_interface(spec, backend) -> None:
    assert isinstance(backend, MilpBackend)
    assert backend.name == spec.name
    assert tuple(backend.capabilities) == tuple(spec.capabilities)
    model = backend.new_model()
    assert isinstance(model, MilpModel)
    assert model.num_variables == 0 and model.num_rows == 0


def test_lp_relaxation_then_mip_on_one_model(backend) -> None:
    model = _knapsack(backend.new_model())
    relaxed = model.solve(Budget(10).start(), relax=True)
    assert relaxed.status is MilpStatus.OPTIMAL
    assert relaxed.objective == pytest.approx(-6.5)
    assert relaxed.bound == pytest.approx(-6.5)
    integer = model.solve(Budget(10).start())
    assert integer.status is MilpStatus.OPTIMAL
    assert integer.objective == pytest.approx(-5.0)
    assert integer.bound == pytest.approx(-5.0, abs=1e-6)
    assert relaxed.bound <= integer.objective
    assert np.allclose(integer.values, [0, 1, 1])
    assert integer.has_solution and integer.seconds >= 0


def _brute_force(cost, upper, matrix, lower_rows, upper_rows) -> float:
    best = math.inf
    for point in itertools.product(*(range(int(u) + 1) for u in upper)):
        x = np.array(point, dtype=float)
        activity = matrix @ x
        if np.all(activity >= lower_rows - 1e-9) and np.all(activity <= upper_rows + 1e-9):
            best = min(best, float(cost @ x))
    return best


def test_same_optimum_as_brute_force_on_small_milps(backend) -> None:
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(12):
        n, m = 4, 3
        cost = rng.integers(-5, 6, n).astype(float)
        upper = rng.integers(1, 4, n).astype(float)
        matrix = rng.integers(-3, 4, (m, n)).astype(float)
        lower_rows = np.where(rng.random(m) < 0.5, -np.inf, rng.integers(-4, 2, m))
        upper_rows = np.where(rng.random(m) < 0.3, np.inf, rng.integers(2, 8, m))
        expected = _brute_force(cost, upper, matrix, lower_rows, upper_rows)
        model = backend.new_model()
        model.add_variables(n, cost=cost, lower=0.0, upper=upper, integer=True)
        model.add_rows_from_lists([(np.arange(n), row) for row in matrix], lower_rows,
                                  upper_rows)
        solution = model.solve(Budget(10).start())
        if math.isinf(expected):
            assert solution.status is MilpStatus.INFEASIBLE
            continue
        assert solution.status is MilpStatus.OPTIMAL
        assert solution.objective == pytest.approx(expected)
        assert float(cost @ solution.values) == pytest.approx(expected)
        checked += 1
    assert checked >= 6


OTHER_SPECS = [spec for spec in SPECS if spec.name != "highs"]  # vs. the reference


@pytest.mark.parametrize("other_spec", OTHER_SPECS, ids=[spec.name for spec in OTHER_SPECS])
def test_mixed_integer_agrees_with_highs(other_spec) -> None:
    backend = _backend(other_spec)
    rng = np.random.default_rng(5)
    for _ in range(5):
        n, m = 8, 5
        cost = rng.normal(size=n)
        upper = np.where(rng.random(n) < 0.3, np.inf, rng.integers(1, 5, n))
        integer = rng.random(n) < 0.5
        dense = np.where(rng.random((m, n)) < 0.6, rng.normal(size=(m, n)), 0.0)
        dense[0] = np.abs(dense[0]) + 0.1  # bounds the free columns
        starts = np.arange(m) * n
        lower_rows = np.full(m, -np.inf)
        upper_rows = rng.random(m) * 4 + 1
        objectives = []
        for model in (HighsModel(), backend.new_model()):
            model.add_variables(n, cost=cost, upper=upper, integer=integer)
            model.add_rows(lower_rows, upper_rows, starts, np.tile(np.arange(n), m),
                           dense.ravel())
            solution = model.solve(Budget(10).start())
            assert solution.status is MilpStatus.OPTIMAL
            objectives.append(solution.objective)
        assert objectives[1] == pytest.approx(objectives[0], abs=1e-6)


def test_cut_loop_rows_between_solves(backend) -> None:
    model = _knapsack(backend.new_model())
    assert model.solve(Budget(10).start()).objective == pytest.approx(-5.0)
    rows = model.add_rows(-np.inf, [0.5], [0], [2], [1.0])
    assert rows.tolist() == [1]
    again = model.solve(Budget(10).start())
    assert again.objective == pytest.approx(-3.0)
    rows = model.add_rows_from_lists([([1], [1.0])], -np.inf, 0.0)
    assert rows.tolist() == [2]
    assert model.solve(Budget(10).start()).objective == pytest.approx(-1.0)
    assert model.num_rows == 3 and model.num_variables == 3
    columns = model.add_variables(1, cost=-10.0, upper=1.0, integer=True)
    assert columns.tolist() == [3]
    model.add_rows(-np.inf, 0.5, [0, 1], [3], [1.0])  # trailing total accepted
    assert model.solve(Budget(10).start()).objective == pytest.approx(-1.0)
    model.set_bounds([0, 3], 0.0, [0.0, 0.0])
    assert model.solve(Budget(10).start(), relax=True).objective == pytest.approx(-1.5)


def test_csr_rows_with_a_trailing_total_and_lists(backend) -> None:
    model = backend.new_model()
    assert model.add_variables(2, cost=[1.0, 1.0]).tolist() == [0, 1]
    assert model.add_variables(0).size == 0
    assert model.add_rows([1.0, 1.0], np.inf, [0, 1, 2], [0, 1], [1.0, 1.0]).tolist() == [0, 1]
    model.add_rows_from_lists([([0, 1], [1.0, 1.0])], 3.0, np.inf)
    assert model.add_rows_from_lists([], 0.0, 1.0).size == 0
    solution = model.solve()
    assert solution.status is MilpStatus.OPTIMAL
    assert solution.objective == pytest.approx(3.0)


def test_infeasible_model_then_relaxed_bounds(backend) -> None:
    model = backend.new_model()
    model.add_variables(1, cost=1.0, upper=1.0, integer=True)
    model.add_rows(2.0, np.inf, [0], [0], [1.0])
    solution = model.solve(Budget(10).start())
    assert solution.status is MilpStatus.INFEASIBLE
    assert solution.values is None and solution.bound == math.inf
    assert model.solve(Budget(10).start(), relax=True).status is MilpStatus.INFEASIBLE
    model.set_bounds([0], 0.0, 3.0)
    assert model.solve().objective == pytest.approx(2.0)


def test_expired_deadline_is_a_time_limit_not_an_error(backend) -> None:
    model = _knapsack(backend.new_model())
    solution = model.solve(Budget(1e-9).start())
    assert solution.status is MilpStatus.TIME_LIMIT
    assert not solution.has_solution
    assert solution.bound == -math.inf and math.isnan(solution.objective)


def test_deadline_reached_during_the_solve(backend) -> None:
    rng = np.random.default_rng(8)
    n = 300
    weights = rng.integers(1, 1000, (2, n)).astype(float)
    values = rng.integers(1, 1000, n).astype(float)
    model = backend.new_model()
    model.add_variables(n, cost=-values, upper=1.0, integer=True)
    model.add_rows(-np.inf, weights.sum(axis=1) / 3, [0, n], np.tile(np.arange(n), 2),
                   weights.ravel())
    solution = model.solve(Budget(0.002).start())
    assert solution.status in (MilpStatus.TIME_LIMIT, MilpStatus.OPTIMAL)
    if solution.has_solution:
        assert solution.objective == pytest.approx(float(-values @ solution.values))
        assert solution.bound <= solution.objective + 1e-6
    else:
        assert math.isnan(solution.objective)


def test_cutoff_prunes_solutions_no_better(backend) -> None:
    model = _knapsack(backend.new_model())
    pruned = model.solve(Budget(10).start(), cutoff=-5.5)
    assert pruned.status in (MilpStatus.OBJECTIVE_BOUND, MilpStatus.INFEASIBLE)
    assert not pruned.has_solution and pruned.bound == math.inf
    kept = model.solve(Budget(10).start(), cutoff=-4.5)
    assert kept.status is MilpStatus.OPTIMAL and kept.objective == pytest.approx(-5.0)


def _random_lp(seed: int, model: MilpModel) -> tuple[np.ndarray, np.ndarray]:
    """A bounded LP with equality, upper, lower and ranged rows and free columns."""
    rng = np.random.default_rng(seed)
    n, m = 9, 6
    cost = rng.normal(size=n)
    lower = np.where(rng.random(n) < 0.2, -np.inf, -rng.random(n))
    upper = np.where(rng.random(n) < 0.2, np.inf, rng.random(n) * 2 + 0.5)
    dense = np.where(rng.random((m, n)) < 0.7, rng.normal(size=(m, n)), 0.0)
    dense[0] = rng.random(n) + 0.5
    dense[1] = -(rng.random(n) + 0.5)
    row_lower = np.array([-np.inf, -np.inf, 0.3, -np.inf, -1.0, -0.5])
    row_upper = np.array([3.0, 3.0, 0.3, 1.0, np.inf, 0.8])
    model.add_variables(n, cost=cost, lower=lower, upper=upper,
                        integer=rng.random(n) < 0.5)  # ignored: solved relaxed
    model.add_rows(row_lower, row_upper, np.arange(m) * n, np.tile(np.arange(n), m),
                   dense.ravel())
    return cost, dense


OTHER_DUAL_SPECS = [spec for spec in DUAL_SPECS if spec.name != "highs"]  # vs. the reference


@pytest.mark.parametrize("dual_spec", OTHER_DUAL_SPECS,
                         ids=[spec.name for spec in OTHER_DUAL_SPECS])
def test_lp_duals_agree_with_highs(dual_spec) -> None:
    backend = _backend(dual_spec)
    compared = 0
    for seed in range(10):
        reference_model = HighsModel()
        cost, dense = _random_lp(seed, reference_model)
        reference = reference_model.solve(Budget(10).start(), relax=True)
        if reference.status is not MilpStatus.OPTIMAL:
            continue
        model = backend.new_model()
        _random_lp(seed, model)
        solution = model.solve(Budget(10).start(), relax=True)
        assert solution.status is MilpStatus.OPTIMAL
        assert solution.objective == pytest.approx(reference.objective, abs=1e-7)
        assert solution.reduced_costs is not None and solution.row_duals is not None
        # the documented convention: reduced costs are c - A^T y.
        assert np.allclose(solution.reduced_costs, cost - dense.T @ solution.row_duals,
                           atol=1e-7)
        assert np.allclose(solution.row_duals, reference.row_duals, atol=1e-6)
        assert np.allclose(solution.reduced_costs, reference.reduced_costs, atol=1e-6)
        compared += 1
    assert compared >= 5


def test_lp_duals_on_a_known_lp(backend, spec) -> None:
    if LP_DUALS not in spec.capabilities:
        pytest.skip(f"backend {spec.name!r} does not offer lp_duals")
    # min x0 + 2 x1  s.t.  x0 + x1 >= 1 (row 0, active at its lower side), x <= 5.
    model = backend.new_model()
    model.add_variables(2, cost=[1.0, 2.0], upper=5.0)
    model.add_rows(1.0, np.inf, [0], [0, 1], [1.0, 1.0])
    solution = model.solve(relax=True)
    assert solution.objective == pytest.approx(1.0)
    assert solution.row_duals == pytest.approx([1.0])
    assert solution.reduced_costs == pytest.approx([0.0, 1.0])


class _ThirdPartyBackend:
    """A backend a third party might ship: HiGHS models, declaring only ``milp``."""

    name = "third_party_milp"
    capabilities = (MILP,)

    def __init__(self, options) -> None:
        self.options = options

    def new_model(self) -> HighsModel:
        return HighsModel()


class _ThirdPartyPlugin:
    @staticmethod
    @hookimpl
    def maneuver_register_backends():
        return [BackendSpec(name="third_party_milp", factory=_ThirdPartyBackend,
                            capabilities=_ThirdPartyBackend.capabilities,
                            summary="test double")]


def _stack_text(solver: str, backend: str) -> str:
    return (f'problem = "itinerary"\n[solver]\nname = "{solver}"\n'
            f'[backend]\nname = "{backend}"\n')


def test_a_third_party_backend_serves_the_flow_model_and_is_refused_without_duals() -> None:
    from maneuver.problems.itinerary import generators

    host = plugin_host_for_tests([("third_party_milp", _ThirdPartyPlugin())])
    flow = Stack(parse_stack_text(_stack_text("flow", "third_party_milp"), "flow-tp.toml"),
                 host)
    assert isinstance(flow.components.backend, _ThirdPartyBackend)
    reference = load_stack("itinerary/dp", host=host)
    graph = generators.random_connected_graph(12, 0.3, seed=4)
    for mission in generators.uniform_instances(graph, 3, 4, seed=4):
        result = flow.solve(mission)
        assert result.stats["backend"] == "third_party_milp"
        assert result.objective == pytest.approx(reference.solve(mission).objective)
    for solver in ("closure_milp", "auto"):
        with pytest.raises(ConfigError, match="lp_duals") as caught:
            Stack(parse_stack_text(_stack_text(solver, "third_party_milp"), "tp.toml"), host)
        assert caught.value.field == "backend.name"
        assert "highs" in str(caught.value)
