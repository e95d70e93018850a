"""Hostile third-party plugins are isolated in default mode and fatal in strict mode:
each is reported in one line and every other plugin keeps working."""

from __future__ import annotations

import importlib.metadata
import sys
import types

import pytest

import maneuver
from maneuver.errors import PluginError
from maneuver.plugin_host import build_plugin_host
from maneuver.specs import CommandSpec, SolverSpec
from maneuver.stack import load_stack
from maneuver.testing import fake_entry_points

sys.path.insert(0, __file__.rsplit("/", 1)[0])
import toy_plugin


def _exit_at_import():
    sys.exit(3)


def _typo_module() -> types.ModuleType:
    module = types.ModuleType("typo")

    @maneuver.hookimpl
    def maneuver_register_solver():  # missing the final s
        return []

    module.maneuver_register_solver = maneuver_register_solver
    return module


def _second_bnb_module() -> types.ModuleType:
    module = types.ModuleType("second_bnb")

    @maneuver.hookimpl(trylast=True)
    def maneuver_register_solvers():
        return [SolverSpec(name="bnb", factory=lambda config, components: None,
                           applies_to=("itinerary",))]

    module.maneuver_register_solvers = maneuver_register_solvers
    return module


def _solve_command_module() -> types.ModuleType:
    module = types.ModuleType("solver_cmd")
    module.maneuver_register_commands = maneuver.hookimpl(
        lambda: [CommandSpec(name="solve", add_arguments=lambda parser: None,
                             run=lambda args, host: 7)],
        specname="maneuver_register_commands")
    return module


def _raising_listener() -> types.ModuleType:
    module = types.ModuleType("listener")

    @maneuver.hookimpl
    def maneuver_solve_start(stack, instance):
        raise RuntimeError("listener is broken")

    @maneuver.hookimpl
    def maneuver_solve_finish(stack, instance, result):
        raise RuntimeError("listener is broken")

    module.maneuver_solve_start = maneuver_solve_start
    module.maneuver_solve_finish = maneuver_solve_finish
    return module


# -- sys.exit at import -----------------------------------------------------------

def test_a_plugin_calling_sys_exit_at_import_is_reported(monkeypatch):
    fake_entry_points(monkeypatch, {"quitter": _exit_at_import, "toy": toy_plugin})
    host = build_plugin_host()
    assert "toy_exhaustive" in host.registry.names("solver")
    assert [e.plugin for e in host.errors] == ["quitter"]
    assert "SystemExit: 3" in str(host.errors[0])


def test_a_real_module_calling_sys_exit_at_import_is_reported(monkeypatch, tmp_path):
    (tmp_path / "hostile_quitter_module.py").write_text("import sys\nsys.exit(3)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "hostile_quitter_module", raising=False)
    fake_entry_points(monkeypatch, {"toy": toy_plugin})
    points = list(importlib.metadata.entry_points(group="maneuver"))
    points.append(importlib.metadata.EntryPoint(name="quitter", value="hostile_quitter_module",
                                                group="maneuver"))
    real = importlib.metadata.entry_points
    monkeypatch.setattr(importlib.metadata, "entry_points",
                        lambda **params: importlib.metadata.EntryPoints(points)
                        if params.get("group") == "maneuver" else real(**params))
    host = build_plugin_host()
    assert "toy_exhaustive" in host.registry.names("solver")
    assert [e.plugin for e in host.errors] == ["quitter"]


def test_sys_exit_at_import_is_fatal_in_strict_mode(monkeypatch):
    fake_entry_points(monkeypatch, {"quitter": _exit_at_import})
    monkeypatch.setenv("MANEUVER_STRICT_PLUGINS", "1")
    with pytest.raises(PluginError, match="quitter"):
        build_plugin_host()


def test_the_cli_keeps_working_beside_a_plugin_calling_sys_exit(monkeypatch, capsys):
    from maneuver.cli.main import main

    fake_entry_points(monkeypatch, {"quitter": _exit_at_import})
    assert main(["stacks"]) == 0
    captured = capsys.readouterr()
    assert "itinerary/dp" in captured.out
    warnings = captured.err.strip().splitlines()
    assert len(warnings) == 1 and warnings[0].startswith("maneuver: warning: plugin 'quitter'")


# -- a misspelled hook in one installed plugin --------------------------------------

def test_a_misspelled_hook_skips_only_that_plugin(monkeypatch):
    fake_entry_points(monkeypatch, {"typo": _typo_module(), "toy": toy_plugin})
    host = build_plugin_host()
    assert "toy_exhaustive" in host.registry.names("solver")
    assert "bnb" in host.registry.names("solver")
    assert [e.plugin for e in host.errors] == ["typo"]
    assert "misspelled" in str(host.errors[0])
    assert "maneuver_register_solver" in str(host.errors[0])
    assert host.manager.get_plugin("typo") is None


def test_a_misspelled_hook_is_fatal_in_strict_mode(monkeypatch):
    fake_entry_points(monkeypatch, {"typo": _typo_module(), "toy": toy_plugin})
    monkeypatch.setenv("MANEUVER_STRICT_PLUGINS", "1")
    with pytest.raises(PluginError, match="misspelled"):
        build_plugin_host()


def test_plugins_command_lists_the_misspelled_plugin(monkeypatch, capsys):
    from maneuver.cli.main import main

    fake_entry_points(monkeypatch, {"typo": _typo_module(), "toy": toy_plugin})
    assert main(["plugins"]) == 0
    captured = capsys.readouterr()
    assert "toy_exhaustive" in captured.out
    assert "plugin 'typo'" in captured.out.split("plugins that failed to load:")[1]
    assert len(captured.err.strip().splitlines()) == 1


# -- a second bnb with trylast ------------------------------------------------------

def test_a_second_bnb_with_trylast_keeps_the_first(monkeypatch):
    fake_entry_points(monkeypatch, {"second_bnb": _second_bnb_module(), "toy": toy_plugin})
    host = build_plugin_host()
    assert host.registry.registered("solver", "bnb").distribution == "maneuver"
    assert [e.plugin for e in host.errors] == ["second_bnb"]
    assert "registered by both" in str(host.errors[0])
    assert "toy_exhaustive" in host.registry.names("solver")


# -- a plugin command named like a built-in one --------------------------------------

def test_a_plugin_command_named_solve_is_refused(monkeypatch, capsys, tmp_path):
    from maneuver.cli.main import main

    fake_entry_points(monkeypatch, {"solver_cmd": _solve_command_module()})
    assert main(["stacks"]) == 0
    captured = capsys.readouterr()
    assert "itinerary/dp" in captured.out
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and "command 'solve'" in err[0] and "ignored" in err[0]
    with pytest.raises(SystemExit) as info:  # the built-in solve is still there
        main(["solve", "--time-limit", "-1", "x.json"])
    assert info.value.code == 2


def test_a_plugin_command_named_solve_is_fatal_in_strict_mode(monkeypatch, capsys):
    from maneuver.cli.main import main

    fake_entry_points(monkeypatch, {"solver_cmd": _solve_command_module()})
    monkeypatch.setenv("MANEUVER_STRICT_PLUGINS", "1")
    assert main(["stacks"]) == 2
    assert "command 'solve'" in capsys.readouterr().err


# -- an event hook that raises -------------------------------------------------------

def _toy_stack(tmp_path, host):
    stack_file = tmp_path / "toy.toml"
    stack_file.write_text('problem = "toy"\n[solver]\nname = "toy_exhaustive"\n')
    return load_stack(stack_file, host=host)


def test_a_raising_event_hook_is_reported_once_and_the_solve_goes_on(tmp_path, capsys):
    events = []
    good = types.ModuleType("good")
    good.maneuver_solve_finish = maneuver.hookimpl(
        lambda stack, instance, result: events.append(str(result.status)),
        specname="maneuver_solve_finish")
    host = build_plugin_host(autoload=False, strict=False, extra_plugins=[
        ("listener", _raising_listener()), ("good", good), ("toy", toy_plugin)])
    stack = _toy_stack(tmp_path, host)
    for _ in range(3):
        result = stack.solve(toy_plugin.ToyInstance(((1.0, 2.0),)))
        assert result.status is maneuver.Status.OPTIMAL
    assert events == ["optimal"] * 3  # the other plugin's hook still ran every time
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("maneuver: warning: plugin 'listener'")
    assert "RuntimeError: listener is broken" in err[0]


def test_a_raising_event_hook_is_fatal_in_strict_mode(tmp_path):
    host = build_plugin_host(autoload=False, strict=True, extra_plugins=[
        ("listener", _raising_listener()), ("toy", toy_plugin)])
    stack = _toy_stack(tmp_path, host)
    with pytest.raises(PluginError, match="listener"):
        stack.solve(toy_plugin.ToyInstance(((1.0, 2.0),)))


def test_a_raising_incumbent_hook_does_not_fail(tmp_path, capsys):
    from maneuver.stack import SolveContext

    module = types.ModuleType("incumbent")
    module.maneuver_incumbent = maneuver.hookimpl(
        lambda stack, objective, source: 1 / 0, specname="maneuver_incumbent")
    host = build_plugin_host(autoload=False, strict=False,
                             extra_plugins=[("incumbent", module), ("toy", toy_plugin)])
    stack = _toy_stack(tmp_path, host)
    context = SolveContext(stack, maneuver.Budget().start())
    context.report_incumbent(3.0, "probe")
    context.report_incumbent(2.0, "probe")
    assert len(context.incumbents) == 2
    assert "ZeroDivisionError" in capsys.readouterr().err
