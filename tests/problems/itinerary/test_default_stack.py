"""The default itinerary stack picks the method by the instance, and stays exact.

Its three ways (Held-Karp, the closure MILP, the stack's improvers then the closure
MILP) are checked against Held-Karp, itself checked against brute force elsewhere;
a component whose extra is absent is replaced by its ``fallback`` and the result says
so; the bound is never ``-inf`` once the terminal matrix is known.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import maneuver
from maneuver import Budget
from maneuver.errors import MissingDependencyError, UnknownComponentError
from maneuver.plugin_host import build_plugin_host
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.solvers.bounds import instant_lower_bound
from maneuver.problems.itinerary.solvers.brute_force import brute_force_order
from maneuver.problems.itinerary.testing import COST_KINDS, random_terminal_costs
from maneuver.specs import HeuristicSpec
from maneuver.stack import load_stack, stack_from_text


def _missions(k: int, count: int, seed: int, nodes: int = 60):
    graph = generators.random_connected_graph(nodes, 0.15, seed=seed)
    return generators.uniform_instances(graph, count, (k, k), seed=seed)


def test_each_way_of_the_default_is_taken_and_exact():
    held_karp = load_stack("itinerary/dp")
    shipped = load_stack("itinerary")
    # the improver way from 13 mandatory nodes on, so that Held-Karp can check it
    improving = stack_from_text(
        'problem = "itinerary"\n[solver]\nname = "auto"\nimprove_from = 13\n'
        '[[heuristics]]\nname = "fast_tsp"\nfallback = "local_search"\n', "improving")
    ways = {}
    for k, stack in ((8, shipped), (14, shipped), (14, improving)):
        for mission in _missions(k, 3, seed=k):
            expected = held_karp.solve(mission)
            result = stack.solve(mission, Budget(time_limit=60))
            assert str(result.status) == "optimal", result.message
            assert result.objective == pytest.approx(expected.objective)
            ways.setdefault(result.stats["chosen_solver"], 0)
            ways[result.stats["chosen_solver"]] += 1
    assert set(ways) == {"dp", "closure_milp", "local_then_closure_milp"}


def _needy_host():
    module = type(maneuver)("needy_orders")
    module.maneuver_register_heuristics = maneuver.hookimpl(
        lambda: [HeuristicSpec(name="needy_order", factory=lambda options: None,
                               applies_to=("itinerary",),
                               requires=("definitely_not_a_module_xyz",), extra="fast")],
        specname="maneuver_register_heuristics")
    return build_plugin_host(extra_plugins=[("needy_orders", module)])


def _stack_text(fallback: str | None) -> str:
    line = f'fallback = "{fallback}"\n' if fallback else ""
    return ('problem = "itinerary"\n[solver]\nname = "auto"\nimprove_from = 5\n'
            f'[[heuristics]]\nname = "needy_order"\n{line}')


def test_a_missing_extra_is_replaced_by_its_fallback_and_said():
    host = _needy_host()
    stack = stack_from_text(_stack_text("local_search"), "needy.toml", host)
    assert [h.name for h in stack.components.heuristics] == ["local_search"]
    mission = _missions(6, 1, seed=3)[0]
    result = stack.solve(mission)
    assert str(result.status) == "optimal"
    (line,) = result.stats["substitutions"]
    assert "needy_order" in line and "definitely_not_a_module_xyz" in line
    assert "maneuver[fast]" in line and "'local_search' runs instead" in line
    with pytest.raises(MissingDependencyError, match="definitely_not_a_module_xyz"):
        stack_from_text(_stack_text(None), "needy.toml", host)
    with pytest.raises(UnknownComponentError, match="no_such_order"):
        stack_from_text(_stack_text("no_such_order"), "needy.toml", host)


def test_an_installed_component_is_kept_and_nothing_is_said():
    pytest.importorskip("fast_tsp")
    stack = load_stack("itinerary")
    assert [h.name for h in stack.components.heuristics] == ["fast_tsp"]
    result = stack.solve(_missions(6, 1, seed=4)[0])
    assert "substitutions" not in result.stats


@pytest.mark.parametrize("kind", COST_KINDS)
def test_the_instant_bound_is_admissible(kind):
    rng = np.random.default_rng(7)
    tight = 0
    for _ in range(20):
        costs = random_terminal_costs(rng, int(rng.integers(1, 7)), kind)
        optimum = brute_force_order(costs).cost
        bound = instant_lower_bound(costs)
        assert bound <= optimum + 1e-9
        tight += bound >= 0.8 * optimum
    assert tight > 0  # a bound that is always -inf or 0 would pass the line above


@pytest.mark.parametrize("seconds", [0.05, 0.3])
def test_the_default_reports_a_bound_even_when_the_search_takes_the_budget(seconds):
    mission = _missions(150, 1, seed=9, nodes=200)[0]
    result = load_stack("itinerary").solve(mission, Budget(time_limit=seconds))
    assert result.objective is not None, result.message
    assert result.bound is not None and math.isfinite(result.bound)
    assert 0 < result.bound <= result.objective
