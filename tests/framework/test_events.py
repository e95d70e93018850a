"""Events reach every listening plugin through pluggy's own calling, one plugin at a
time, so a failing plugin neither stops the others nor the solve; shipped stacks are
read once per host."""

from __future__ import annotations

import types

import maneuver
from maneuver.events import fire_event
from maneuver.named_stacks import named_stacks, resolve_stack
from maneuver.plugin_host import build_plugin_host


def _plugin(name: str, calls: list, fail: bool = False, wrapper: bool = False):
    module = types.ModuleType(name)
    if wrapper:
        def maneuver_solve_start(stack, instance):
            calls.append((name, "before"))
            outcome = yield
            calls.append((name, "after"))
            return outcome
        module.maneuver_solve_start = maneuver.hookimpl(wrapper=True)(maneuver_solve_start)
    else:
        def maneuver_solve_start(stack, instance):
            calls.append((name, instance))
            if fail:
                raise RuntimeError("listener broke")
        module.maneuver_solve_start = maneuver.hookimpl(maneuver_solve_start)
    return module


def test_each_listener_runs_in_pluggy_order_and_a_failure_stops_no_other(capsys):
    calls: list = []
    host = build_plugin_host(autoload=False, strict=False, extra_plugins=[
        ("first", _plugin("first", calls)), ("broken", _plugin("broken", calls, fail=True)),
        ("last", _plugin("last", calls))])
    fire_event(host, "maneuver_solve_start", stack=None, instance="job-1")
    fire_event(host, "maneuver_solve_start", stack=None, instance="job-2")
    assert calls == [("last", "job-1"), ("broken", "job-1"), ("first", "job-1"),
                     ("last", "job-2"), ("broken", "job-2"), ("first", "job-2")]
    warnings = capsys.readouterr().err.strip().splitlines()
    assert len(warnings) == 1 and "'broken'" in warnings[0] and "listener broke" in warnings[0]


def test_a_hook_wrapper_runs_through_pluggy_around_its_own_call():
    calls: list = []
    host = build_plugin_host(autoload=False, strict=True, extra_plugins=[
        ("plain", _plugin("plain", calls)), ("wrapping", _plugin("wrapping", calls,
                                                                 wrapper=True))])
    fire_event(host, "maneuver_solve_start", stack=None, instance="job")
    assert ("plain", "job") in calls
    assert calls.index(("wrapping", "before")) < calls.index(("wrapping", "after"))


def test_shipped_stacks_are_read_once_per_host(monkeypatch):
    host = build_plugin_host(autoload=False)
    first = named_stacks(host)
    assert "itinerary/dp" in first
    monkeypatch.setattr("maneuver.named_stacks._read_named_stacks",
                        lambda host: (_ for _ in ()).throw(AssertionError("read again")))
    assert named_stacks(host) == first
    assert resolve_stack("itinerary/dp", host).solver.name == "dp"
    first.clear()  # callers get a copy
    assert named_stacks(host)
