"""Assembly of a stack: every extension point is a registry object, checked before a solve.

Backends are refused when they lack a capability the solver needs, a solver's default
backend is built through the registry, model-guided components receive the one model
the stack loaded, executors are looked up like any component, and a solver's status
must be one its problem declares.
"""

from __future__ import annotations

import types
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import pytest

import maneuver
from maneuver.config import parse_stack_text
from maneuver.errors import ConfigError, PluginError
from maneuver.plugin_host import build_plugin_host
from maneuver.specs import (
    BackendSpec,
    CapabilitySpec,
    ExecutorSpec,
    HeuristicSpec,
    ModelSpec,
    ProblemSpec,
    SolverSpec,
)
from maneuver.stack import SolverComponents, Stack


@dataclass(frozen=True)
class ModelOptions:
    checkpoint: str = ""
    scale: float = 1.0


class CountingModel:
    loads = 0

    def __init__(self, options: ModelOptions) -> None:
        CountingModel.loads += 1
        self.scale = options.scale


class GuidedHeuristic:
    name = "guided"

    def __init__(self, options, model: CountingModel) -> None:
        self.model = model

    def prepare(self, prepared):
        return self


class Backend:
    def __init__(self, name: str) -> None:
        self.name = name


class EchoSolver:
    """Returns what it was given, so the tests can look at the components."""

    def __init__(self, config, components: SolverComponents) -> None:
        self.components = components

    def solve(self, instance, context) -> maneuver.Result:
        status = instance.get("status", "optimal")
        return maneuver.Result(status, {"backend": getattr(self.components.backend, "name",
                                                            None), "value": instance["value"]},
                               float(instance["value"]), float(instance["value"]))


class InlineExecutor:
    """A third executor, to show batch solves go through the one a stack names."""

    used = 0

    def __init__(self, options) -> None:
        pass

    def imap_unordered(self, fn, jobs, *, label=""):
        InlineExecutor.used += 1
        for index, job in reversed(list(enumerate(jobs))):
            yield index, fn(job)

    def map(self, fn, jobs, *, label=""):
        return [fn(job) for job in jobs]


def plugin() -> types.ModuleType:
    module = types.ModuleType("assembly_probe")
    only = ("probe",)
    module.maneuver_register_problems = maneuver.hookimpl(
        lambda: [ProblemSpec(name="probe", statuses=("optimal", "unknown"))],
        specname="maneuver_register_problems")
    module.maneuver_register_solvers = maneuver.hookimpl(lambda: [
        SolverSpec(name="needs_milp", factory=EchoSolver, applies_to=only,
                   uses=("backend", "heuristics"), backend_capabilities=("toy_lp", "toy_duals"),
                   default_backend="full_milp"),
        SolverSpec(name="needs_dtn", factory=EchoSolver, applies_to=only, uses=("backend",),
                   backend_capabilities=("toy_dtn",)),
        SolverSpec(name="plain", factory=EchoSolver, applies_to=only),
    ], specname="maneuver_register_solvers")
    module.maneuver_register_backends = maneuver.hookimpl(lambda: [
        BackendSpec(name="full_milp", factory=lambda o: Backend("full_milp"),
                    capabilities=("toy_lp", "toy_duals")),
        BackendSpec(name="bare_milp", factory=lambda o: Backend("bare_milp"),
                    capabilities=("toy_lp",)),
    ], specname="maneuver_register_backends")
    module.maneuver_register_models = maneuver.hookimpl(lambda: [
        ModelSpec(name="counting", factory=CountingModel, config=ModelOptions,
                  architecture="toy-gcn"),
        ModelSpec(name="other_arch", factory=CountingModel, config=ModelOptions,
                  architecture="toy-mpnn"),
    ], specname="maneuver_register_models")
    module.maneuver_register_heuristics = maneuver.hookimpl(lambda: [
        HeuristicSpec(name="guided", factory=GuidedHeuristic, applies_to=only,
                      uses_model=True, model_architectures=("toy-gcn",)),
    ], specname="maneuver_register_heuristics")
    module.maneuver_register_executors = maneuver.hookimpl(lambda: [
        ExecutorSpec(name="inline_reversed", factory=InlineExecutor),
    ], specname="maneuver_register_executors")
    return module


@pytest.fixture(scope="module")
def host():
    return build_plugin_host(autoload=False, strict=True, builtins=False,
                             extra_plugins=[("assembly_probe", plugin())])


def stack(host, text: str) -> Stack:
    return Stack(parse_stack_text('problem = "probe"\n' + text, "probe.toml"), host)


def test_the_default_backend_is_built_through_the_registry(host):
    built = stack(host, '[solver]\nname = "needs_milp"\n')
    assert built.components.backend.name == "full_milp"
    assert built.solve({"value": 2}).solution["backend"] == "full_milp"


def test_a_backend_lacking_a_capability_is_refused_when_the_stack_is_built(host):
    with pytest.raises(ConfigError) as info:
        stack(host, '[solver]\nname = "needs_milp"\n[backend]\nname = "bare_milp"\n')
    message = str(info.value)
    assert "probe.toml" in message and "backend.name" in message
    assert "lacks toy_duals" in message and "backends that fit: full_milp" in message


def test_a_solver_needing_a_backend_without_default_says_so(host):
    with pytest.raises(ConfigError, match="needs a backend with toy_dtn"):
        stack(host, '[solver]\nname = "needs_dtn"\n')


def test_a_table_the_solver_does_not_use_is_refused(host):
    with pytest.raises(ConfigError, match="takes no backend"):
        stack(host, '[solver]\nname = "plain"\n[backend]\nname = "full_milp"\n')


def test_a_guided_component_receives_the_one_model_the_stack_loaded(host):
    CountingModel.loads = 0
    built = stack(host, '[solver]\nname = "needs_milp"\n'
                        '[model]\nname = "counting"\nscale = 2.5\n'
                        '[[heuristics]]\nname = "guided"\n[[heuristics]]\nname = "guided"\n')
    first, second = built.components.heuristics
    assert first.model is second.model is built.components.model
    assert first.model.scale == 2.5 and CountingModel.loads == 1


def test_a_guided_component_without_a_model_is_refused(host):
    with pytest.raises(ConfigError, match=r"heuristics\[0\] 'guided' is guided by a learned"):
        stack(host, '[solver]\nname = "needs_milp"\n[[heuristics]]\nname = "guided"\n')


def test_a_model_of_another_architecture_is_refused(host):
    with pytest.raises(ConfigError, match="architecture toy-gcn, not 'toy-mpnn'"):
        stack(host, '[solver]\nname = "needs_milp"\n[model]\nname = "other_arch"\n'
                    '[[heuristics]]\nname = "guided"\n')


def test_a_model_nothing_uses_is_refused(host):
    with pytest.raises(ConfigError, match="takes no model"):
        stack(host, '[solver]\nname = "plain"\n[model]\nname = "counting"\n')


def test_model_options_are_validated(host):
    with pytest.raises(ConfigError, match=r"model\.scal"):
        stack(host, '[solver]\nname = "needs_milp"\n[model]\nname = "counting"\nscal = 1\n'
                    '[[heuristics]]\nname = "guided"\n')


def test_the_executor_table_is_looked_up_and_runs_batch_solves(host):
    with pytest.raises(maneuver.UnknownComponentError, match="inline_reversed"):
        stack(host, '[solver]\nname = "plain"\n[executor]\nname = "inline_reverse"\n')
    built = stack(host, '[solver]\nname = "plain"\n[executor]\nname = "inline_reversed"\n')
    InlineExecutor.used = 0
    results = dict(built.solve_many([{"value": v} for v in (1, 2, 3)]))
    assert InlineExecutor.used == 1
    assert {i: r.objective for i, r in results.items()} == {0: 1.0, 1: 2.0, 2: 3.0}


def test_without_an_executor_batch_solves_run_in_order(host):
    built = stack(host, '[solver]\nname = "plain"\n')
    assert [i for i, _ in built.solve_many([{"value": 1}, {"value": 2}])] == [0, 1]


def test_a_status_the_problem_does_not_declare_is_a_plugin_bug(host):
    built = stack(host, '[solver]\nname = "plain"\n')
    assert built.solve({"value": 1, "status": "unknown"}).status == "unknown"
    with pytest.raises(PluginError, match="'controllable', which problem 'probe' does not"):
        built.solve({"value": 1, "status": "controllable"})


def test_a_backend_object_lacking_its_capability_interface_is_refused(host):
    """The interface comes from the registry, whatever was imported before."""
    @runtime_checkable
    class ToyLp(Protocol):
        def new_model(self) -> object: ...

    @runtime_checkable
    class AnythingGoes(Protocol):
        pass

    def declaring(interface: type) -> types.ModuleType:
        module = types.ModuleType("capability_probe")
        module.maneuver_register_capabilities = maneuver.hookimpl(
            lambda: [CapabilitySpec(name="toy_lp", factory=interface)],
            specname="maneuver_register_capabilities")
        return module

    strict = build_plugin_host(autoload=False, strict=True, builtins=False, extra_plugins=[
        ("assembly_probe", plugin()), ("capability_probe", declaring(ToyLp))])
    with pytest.raises(PluginError, match="'full_milp' declares capability 'toy_lp' but"):
        stack(strict, '[solver]\nname = "needs_milp"\n')
    lenient = build_plugin_host(autoload=False, strict=True, builtins=False, extra_plugins=[
        ("assembly_probe", plugin()), ("capability_probe", declaring(AnythingGoes))])
    assert stack(lenient, '[solver]\nname = "needs_milp"\n').components.backend.name \
        == "full_milp"
    # undeclared capabilities have no interface to check
    assert stack(host, '[solver]\nname = "needs_milp"\n').components.backend.name == "full_milp"


def test_the_shipped_capabilities_are_declared_with_their_interfaces():
    from maneuver.plugins.backends.milp import MilpBackend
    from maneuver.plugins.backends.temporal.plugin import DtnBackend

    shipped = build_plugin_host(autoload=False)
    declared = {entry.spec.name: entry.spec.interface()
                for entry in shipped.registry.entries(CapabilitySpec.kind)}
    assert declared == {"milp": MilpBackend, "lp_duals": MilpBackend, "dtn": DtnBackend}


def test_a_guided_component_without_prepare_is_refused(host):
    original = GuidedHeuristic.prepare
    del GuidedHeuristic.prepare
    try:
        with pytest.raises(PluginError, match="has no prepare"):
            stack(host, '[solver]\nname = "needs_milp"\n[model]\nname = "counting"\n'
                        '[[heuristics]]\nname = "guided"\n')
    finally:
        GuidedHeuristic.prepare = original


def test_solver_components_expose_every_declared_table():
    components = SolverComponents(bound="b")
    assert components.bound == "b" and components.backend is None
    assert components.heuristics == []
    with pytest.raises(AttributeError, match="no component table 'bounds'"):
        _ = components.bounds
