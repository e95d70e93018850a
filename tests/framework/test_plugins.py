"""The plugin host: built-ins, third-party entry points, broken plugins, strict mode."""

from __future__ import annotations

import inspect
import json
import sys
import types

import pytest

import maneuver
from maneuver import hookspecs
from maneuver.errors import MissingDependencyError, PluginError, UnknownComponentError
from maneuver.plugin_host import build_plugin_host, builtin_plugins
from maneuver.specs import SPEC_KINDS, BackendSpec, ComponentSpec, ExecutorSpec
from maneuver.stack import Stack, load_stack, resolve_stack
from maneuver.testing import fake_entry_points

sys.path.insert(0, __file__.rsplit("/", 1)[0])
import toy_plugin


@pytest.fixture
def broken_module(plugin_module) -> types.ModuleType:
    def maneuver_register_solvers():
        raise RuntimeError("this plugin is broken")

    return plugin_module("broken", maneuver_register_solvers)


def test_every_hook_is_documented_and_prefixed():
    specs = [name for name, obj in inspect.getmembers(hookspecs, inspect.isfunction)
             if name.startswith("maneuver_")]
    assert set(specs) == set(hookspecs.REGISTRATION_HOOKS) | set(hookspecs.EVENT_HOOKS)
    for name in specs:
        assert (getattr(hookspecs, name).__doc__ or "").strip(), name


def test_builtins_register_through_the_hooks(pm):
    builtins = builtin_plugins()
    assert {"itinerary", "dtnu", "executors", "backends"} <= set(builtins)
    assert set(builtins.values()) <= set(pm.distributions)
    assert all(pm.distributions[module] == "maneuver" for module in builtins.values())
    assert "local" in pm.registry.names("executor")
    assert "itinerary" in pm.registry.names("problem")
    assert not pm.errors


def test_third_party_entry_point_is_selected_from_a_stack_file(monkeypatch, tmp_path):
    fake_entry_points(monkeypatch, {"toy": toy_plugin})
    host = build_plugin_host(autoload=True)
    entry = host.registry.registered("solver", "toy_exhaustive")
    assert entry.plugin == "toy"
    stack_file = tmp_path / "toy.toml"
    stack_file.write_text('problem = "toy"\n[solver]\nname = "toy_exhaustive"\npenalty = 1.5\n')
    instance_file = tmp_path / "toy.json"
    instance_file.write_text(json.dumps({"groups": [[3, 1, 2], [5, 4]]}))
    stack = load_stack(stack_file, host=host)
    instance = stack.problem.load_instance(instance_file)
    result = stack.solve(instance)
    assert result.status is maneuver.Status.OPTIMAL
    assert result.objective == pytest.approx(1 + 4 + 1.5)
    assert result.solver == "toy_exhaustive"


def test_autoload_off_skips_entry_points(monkeypatch):
    fake_entry_points(monkeypatch, {"toy": toy_plugin})
    monkeypatch.setenv("MANEUVER_DISABLE_PLUGIN_AUTOLOAD", "1")
    host = build_plugin_host()
    assert "toy_exhaustive" not in host.registry.names("solver")


def test_broken_plugin_does_not_stop_the_others(monkeypatch, broken_module):
    fake_entry_points(monkeypatch, {"broken": broken_module, "toy": toy_plugin})
    host = build_plugin_host(autoload=True, strict=False)
    assert "toy_exhaustive" in host.registry.names("solver")
    assert [e.plugin for e in host.errors] == ["broken"]
    assert "this plugin is broken" in str(host.errors[0])
    assert "RuntimeError" in host.errors[0].traceback


def test_strict_mode_makes_a_broken_plugin_fatal(monkeypatch, broken_module):
    fake_entry_points(monkeypatch, {"broken": broken_module})
    monkeypatch.setenv("MANEUVER_STRICT_PLUGINS", "1")
    with pytest.raises(PluginError, match="broken"):
        build_plugin_host(autoload=True)


def test_misspelled_hook_implementation_is_caught(plugin_module):
    def maneuver_register_solver():  # missing the final s
        return []

    module = plugin_module("typo", maneuver_register_solver)
    with pytest.raises(PluginError, match="misspelled"):
        build_plugin_host(autoload=False, extra_plugins=[("typo", module)])


def test_a_plugin_returning_the_wrong_spec_type_is_reported(plugin_module):
    module = plugin_module("wrong", maneuver_register_bounds=lambda: [
        BackendSpec(name="oops", factory=lambda c: None)])
    host = build_plugin_host(autoload=False, extra_plugins=[("wrong", module)])
    assert "oops" not in host.registry.names("bound")
    assert "expected BoundSpec" in str(host.errors[0])


def test_duplicate_names_are_reported_with_both_plugins(plugin_module):
    module = plugin_module("dup", maneuver_register_executors=lambda: [
        ExecutorSpec(name="local", factory=lambda c: None)])
    host = build_plugin_host(autoload=False, extra_plugins=[("dup", module)])
    assert "registered by both" in str(host.errors[0])
    assert host.registry.registered("executor", "local").plugin != "dup"


def test_every_registration_hook_is_collected(plugin_module):
    calls = {}
    hooks = {}
    for hook_name, kind in hookspecs.REGISTRATION_HOOKS.items():
        spec_cls = SPEC_KINDS[kind]

        def register(spec_cls=spec_cls, kind=kind):
            calls[kind] = True
            return [spec_cls(name=f"probe_{kind}", factory=lambda *a: None)]

        hooks[hook_name] = register
    module = plugin_module("everything", **hooks)
    host = build_plugin_host(autoload=False, extra_plugins=[("everything", module)])
    for kind in SPEC_KINDS:
        assert f"probe_{kind}" in host.registry.names(kind), kind
    assert set(calls) == set(SPEC_KINDS)


def test_event_hooks_fire_once_per_solve(tmp_path, plugin_module):
    events = []

    def maneuver_solve_start(stack, instance):
        events.append("start")

    def maneuver_solve_finish(stack, instance, result):
        events.append(("finish", str(result.status)))

    def maneuver_incumbent(stack, objective, source):
        events.append(("incumbent", source))

    module = plugin_module("listener", maneuver_solve_start, maneuver_solve_finish,
                           maneuver_incumbent)
    host = build_plugin_host(autoload=False,
                             extra_plugins=[("listener", module), ("toy", toy_plugin)])
    stack_file = tmp_path / "toy.toml"
    stack_file.write_text('problem = "toy"\n[solver]\nname = "toy_exhaustive"\n')
    stack = load_stack(stack_file, host=host)
    from maneuver.stack import SolveContext

    SolveContext(stack, maneuver.Budget().start()).report_incumbent(3.0, "probe")
    stack.solve(toy_plugin.ToyInstance(((1.0, 2.0),)))
    assert events == [("incumbent", "probe"), "start", ("finish", "optimal")]


def test_unknown_names_suggest_the_closest(pm):
    with pytest.raises(UnknownComponentError, match=r"did you mean 'local'\? known: .*local"):
        pm.registry.get(ExecutorSpec, "locale")
    with pytest.raises(UnknownComponentError, match="unknown stack"):
        resolve_stack("itinerary/dpp", pm)


def test_missing_module_names_the_extra(needy_host):
    spec = ComponentSpec(name="needs_missing", factory=lambda c: None,
                         requires=("definitely_not_a_module_xyz",), extra="sat")
    assert not spec.available
    with pytest.raises(MissingDependencyError,
                       match=r"needs definitely_not_a_module_xyz: pip install 'maneuver\[sat\]'"):
        needy_host.registry.get(BackendSpec, "needy")


def test_stack_rejects_unknown_option_naming_file_and_key(tmp_path):
    host = build_plugin_host(autoload=False, extra_plugins=[("toy", toy_plugin)])
    stack_file = tmp_path / "bad.toml"
    stack_file.write_text('problem = "toy"\n[solver]\nname = "toy_exhaustive"\npenalt = 1\n')
    with pytest.raises(maneuver.ConfigError) as info:
        Stack(resolve_stack(stack_file, host), host)
    message = str(info.value)
    assert str(stack_file) in message and "solver.penalt" in message
    assert "did you mean 'penalty'" in message


def test_a_plugin_command_is_added_to_the_cli(monkeypatch, capsys, plugin_module):
    from maneuver.cli.main import main
    from maneuver.specs import CommandSpec

    def add_arguments(parser):
        parser.add_argument("--name", required=True)

    def run(args, host):
        print(f"hello {args.name}")
        return 3

    module = plugin_module("greeter", maneuver_register_commands=lambda: [
        CommandSpec(name="hello", add_arguments=add_arguments, run=run)])
    fake_entry_points(monkeypatch, {"greeter": module})
    monkeypatch.delenv("MANEUVER_DISABLE_PLUGIN_AUTOLOAD", raising=False)
    assert main(["hello", "--name", "rover"]) == 3
    assert capsys.readouterr().out == "hello rover\n"
