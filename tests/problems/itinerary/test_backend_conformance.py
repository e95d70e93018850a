"""Conformance: every registered MILP backend gives the same optimum as Held-Karp."""

from __future__ import annotations

import pytest

from maneuver.config import parse_stack_text
from maneuver.problems.itinerary import generators
from maneuver.stack import Stack, load_stack
from maneuver.testing import assert_same_optimum


def flow_stack(pm, backend: str) -> Stack:
    text = f'problem = "itinerary"\n[solver]\nname = "flow"\n[backend]\nname = "{backend}"\n'
    return Stack(parse_stack_text(text, f"flow-{backend}.toml"), pm)


def test_every_backend_agrees(pm):
    backends = [entry.spec.name for entry in pm.registry.entries("backend")
                if entry.spec.available and "milp" in entry.spec.capabilities]
    assert "highs" in backends
    if "cvxpy" not in backends:
        pytest.skip("needs the 'cvxpy' extra: pip install 'maneuver[cvxpy]'")
    stacks = {name: flow_stack(pm, name) for name in backends}
    reference = load_stack("itinerary/dp", host=pm)
    checked = 0
    for seed in range(6):
        directed = seed % 2 == 1
        graph = generators.random_connected_graph(14, 0.25, seed=seed, directed=directed)
        for mission in generators.uniform_instances(graph, 2, 4, seed=seed):
            objectives = {name: stack.solve(mission).objective for name, stack in stacks.items()}
            objectives["dp"] = reference.solve(mission).objective
            assert_same_optimum(objectives, context=f"seed {seed}")
            checked += 1
    assert checked == 12
