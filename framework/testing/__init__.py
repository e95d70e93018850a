"""Conformance kit shared by every problem's tests (ARCHITECTURE: rules of the house).

- :func:`plugin_host_for_tests` builds a host with entry-point autoload off, so a
  test never depends on what else is installed.
- :func:`shipped_stacks` / :func:`exact_stacks` derive test matrices from the
  registry; :func:`stack_or_skip` skips a stack whose extra is not installed and
  :func:`needs_extra` a test whose optional module is missing, naming the extra.
- :func:`assert_bound_admissible` checks that a lower bound never exceeds the
  brute-force optimum, over cases the problem supplies.
- :func:`assert_same_optimum` checks that several exact solvers (or backends) agree.
- :func:`check_result_roundtrip` checks a result survives JSON.

A check that cannot fail is a defect: each helper counts what it compared and
refuses an empty set of cases.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from typing import Any, TypeVar

from maneuver.errors import MissingDependencyError
from maneuver.plugin_host import PluginHost, build_plugin_host
from maneuver.result import Result
from maneuver.specs import SolverSpec
from maneuver.stack import Stack, load_stack, named_stacks, resolve_stack

CaseT = TypeVar("CaseT")

TOLERANCE = 1e-7


def plugin_host_for_tests(extra_plugins: Iterable[tuple[str, Any]] = ()) -> PluginHost:
    """A fresh plugin host: built-ins plus ``extra_plugins``, entry points skipped."""
    return build_plugin_host(autoload=False, strict=True, extra_plugins=extra_plugins)


def shipped_stacks(host: PluginHost, problem: str) -> list[str]:
    """Every named stack a problem ships (``problem/stem``), from the registry: a new
    stack file joins every test matrix built on this without editing a list."""
    return sorted(name for name, (owner, _) in named_stacks(host).items()
                  if owner == problem and "/" in name)


def exact_stacks(host: PluginHost, problem: str) -> list[str]:
    """The shipped stacks of ``problem`` whose solver claims optimality
    (``SolverSpec.exact``): the matrix of the cross-checks against brute force."""
    exact = []
    for name in shipped_stacks(host, problem):
        config = resolve_stack(name, host)
        if host.registry.get(SolverSpec, config.solver.name, problem=problem).exact:
            exact.append(name)
    return exact


def needs_extra(module: str, extra: str) -> Any:
    """Import ``module`` or skip the test, naming the extra that installs it
    (``needs_extra("pysat", "sat")`` -> "needs the 'sat' extra: pip install
    'maneuver[sat]'")."""
    import pytest

    return pytest.importorskip(
        module, reason=f"needs the {extra!r} extra: pip install 'maneuver[{extra}]'")


def stack_or_skip(name: str, host: PluginHost) -> Stack:
    """Assemble a shipped stack, skipping the test (naming the extra) when a component
    needs a module that is not installed here."""
    import pytest

    try:
        return load_stack(name, host=host)
    except MissingDependencyError as error:
        pytest.skip(str(error))


def fake_entry_points(monkeypatch: Any, modules: dict[str, object]) -> None:
    """Make ``entry_points(group='maneuver')`` list ``modules`` as installed plugins (a
    module object, or a callable run at load time, standing for a module whose import
    does something), with autoload and strict mode at their defaults; ``monkeypatch``
    is pytest's fixture, which undoes it all after the test."""
    import importlib.metadata
    import sys
    import types

    points = []
    for name, module in modules.items():
        module_name = f"hostile_dist_{name}"
        if isinstance(module, types.ModuleType):
            monkeypatch.setitem(sys.modules, module_name, module)
            points.append(importlib.metadata.EntryPoint(name=name, value=module_name,
                                                        group="maneuver"))
        else:  # "module:attribute" whose import runs ``module``
            holder = types.ModuleType(module_name)
            monkeypatch.setitem(sys.modules, module_name, holder)
            holder.__getattr__ = lambda attr, run=module: run()
            points.append(importlib.metadata.EntryPoint(
                name=name, value=f"{module_name}:plugin", group="maneuver"))
    real = importlib.metadata.entry_points

    def entry_points(**params):
        if params.get("group") == "maneuver":
            return importlib.metadata.EntryPoints(points)
        return real(**params)

    monkeypatch.setattr(importlib.metadata, "entry_points", entry_points)
    monkeypatch.delenv("MANEUVER_DISABLE_PLUGIN_AUTOLOAD", raising=False)
    monkeypatch.delenv("MANEUVER_STRICT_PLUGINS", raising=False)


def square_row(number: int) -> dict[str, int]:
    """A picklable batch job for executor checks (sleeps briefly so jobs overlap)."""
    import time

    time.sleep(0.05)
    return {"job": number, "square": number * number}


def check_interrupted_batch_keeps_rows(executor: Any, path: Any, jobs: int = 40) -> int:
    """Interrupt a batch run through ``executor`` after two rows; assert the CSV keeps
    exactly the rows that were reported, and return how many.  Every executor
    (built-in or third-party) should pass it."""
    import pytest

    from maneuver.batch import read_rows, run_into_csv

    seen: list[dict[str, Any]] = []

    def interrupt_after_two(row: dict[str, Any]) -> str:
        seen.append(row)
        if len(seen) == 2:
            raise KeyboardInterrupt
        return ""

    with pytest.raises(KeyboardInterrupt):
        run_into_csv(executor, square_row, range(jobs), path, ("job", "square"),
                     describe=interrupt_after_two)
    kept = read_rows(path)
    assert [int(r["job"]) for r in kept] == [r["job"] for r in seen]
    assert all(int(r["square"]) == int(r["job"]) ** 2 for r in kept)
    return len(kept)


def _close_or_below(value: float, reference: float) -> bool:
    return value <= reference + TOLERANCE * max(1.0, abs(reference))


def assert_bound_admissible(bound: Callable[[CaseT], float],
                            cases: Iterable[tuple[CaseT, float]], *, name: str = "bound") -> int:
    """Assert ``bound(case) <= optimum`` for every ``(case, optimum)``; returns the count."""
    checked = 0
    for case, optimum in cases:
        value = bound(case)
        if isinstance(value, float) and math.isnan(value):
            raise AssertionError(f"{name} returned NaN on {case!r}")
        if not _close_or_below(value, optimum):
            raise AssertionError(f"{name} = {value} exceeds the optimum {optimum} on {case!r}")
        checked += 1
    if checked == 0:
        raise AssertionError(f"no cases given to check {name}")
    return checked


def assert_same_optimum(objectives: Mapping[str, float | None], *, context: str = "") -> float:
    """Assert every solver reports the same optimum; returns it."""
    if len(objectives) < 2:
        raise AssertionError("comparing fewer than two solvers proves nothing")
    values = {name: value for name, value in objectives.items()}
    missing = [name for name, value in values.items() if value is None]
    if missing:
        raise AssertionError(f"{context}: no objective from {missing}")
    reference = min(v for v in values.values() if v is not None)
    for value in values.values():
        assert value is not None
        if abs(value - reference) > TOLERANCE * max(1.0, abs(reference)):
            raise AssertionError(f"{context}: solvers disagree: {values}")
    return reference


def check_result_roundtrip(result: Result) -> None:
    """Assert ``Result`` survives a JSON round trip unchanged."""
    again = Result.from_json(result.to_json())
    if again.to_dict() != result.to_dict():
        raise AssertionError(f"JSON round trip changed the result: {result!r} -> {again!r}")
