"""A kind of component is one declaration: a spec class decorated with
``component_kind``; its hook, its registry table, its stack table and its attribute on
``SolverComponents`` follow, without touching the framework."""

from __future__ import annotations

import types
from dataclasses import dataclass
from typing import ClassVar

import pytest

import maneuver
from maneuver import hookspecs
from maneuver.config import parse_stack_text
from maneuver.errors import ConfigError, UnknownComponentError
from maneuver.plugin_host import build_plugin_host
from maneuver.specs import SPEC_KINDS, ComponentSpec, ProblemSpec, SolverSpec, component_kind
from maneuver.stack import Stack


@pytest.fixture
def planner_kind():
    """A kind ``planner`` (stack table ``[planner]``) declared for one test only."""

    @component_kind
    @dataclass(frozen=True, kw_only=True)
    class PlannerSpec(ComponentSpec):
        """A route planner a solver may delegate to."""

        kind: ClassVar[str] = "planner"
        plural: ClassVar[str] = "planners"
        stack_table: ClassVar[str | None] = "planner"

    yield PlannerSpec
    del SPEC_KINDS["planner"]


@dataclass(frozen=True)
class GreedyOptions:
    depth: int = 1


class Greedy:
    def __init__(self, options: GreedyOptions) -> None:
        self.depth = options.depth


class DelegatingSolver:
    def __init__(self, config, components) -> None:
        self.planner = components.planner

    def solve(self, instance, context):
        return maneuver.Result("optimal", {"depth": self.planner.depth}, 0.0, 0.0)


def plugin(planner_spec) -> types.ModuleType:
    module = types.ModuleType("planner_plugin")
    module.maneuver_register_problems = maneuver.hookimpl(
        lambda: [ProblemSpec(name="route")], specname="maneuver_register_problems")
    module.maneuver_register_solvers = maneuver.hookimpl(
        lambda: [SolverSpec(name="delegate", factory=DelegatingSolver, uses=("planner",))],
        specname="maneuver_register_solvers")
    module.maneuver_register_planners = maneuver.hookimpl(
        lambda: [planner_spec(name="greedy", factory=Greedy, config=GreedyOptions)],
        specname="maneuver_register_planners")
    return module


def test_a_new_kind_needs_no_framework_edit(planner_kind):
    assert "maneuver_register_planners" in hookspecs.registration_hooks()
    host = build_plugin_host(autoload=False, strict=True, builtins=False,
                             extra_plugins=[("planner_plugin", plugin(planner_kind))])
    assert host.registry.get(planner_kind, "greedy").name == "greedy"
    text = 'problem = "route"\n[solver]\nname = "delegate"\n[planner]\nname = "greedy"\ndepth = 3\n'
    stack = Stack(parse_stack_text(text, "route.toml"), host)
    assert stack.components.planner.depth == 3
    assert stack.solve(object()).solution == {"depth": 3}
    with pytest.raises(ConfigError, match=r"planner\.dept"):
        Stack(parse_stack_text(text.replace("depth", "dept"), "route.toml"), host)
    with pytest.raises(UnknownComponentError, match="did you mean 'greedy'"):
        Stack(parse_stack_text(text.replace('"greedy"', '"gready"'), "route.toml"), host)


def test_without_the_declaration_the_table_is_unknown():
    assert "planner" not in SPEC_KINDS
    with pytest.raises(ConfigError, match="unknown key"):
        parse_stack_text('problem = "route"\n[solver]\nname = "x"\n[planner]\nname = "g"\n',
                         "route.toml")
