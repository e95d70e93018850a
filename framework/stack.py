"""Assembling a stack from its configuration, and the single path of a solve.

``StackConfig + registries -> Stack``; ``Stack.solve(instance, budget) -> Result``.
The CLI, the Python API and the benchmarks all go through :meth:`Stack.solve`.
"""

from __future__ import annotations

import importlib.resources
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from maneuver.budget import Budget, Deadline
from maneuver.config import ComponentChoice, StackConfig, load_stack_file, parse_stack_text
from maneuver.errors import ConfigError, UnknownComponentError
from maneuver.options import build_options
from maneuver.plugin_host import PluginHost, build_plugin_host
from maneuver.registry import suggest
from maneuver.result import Result


@dataclass
class SolverComponents:
    """The components a stack hands its solver (engines hold direct references)."""

    bound: Any = None
    heuristics: list[Any] = field(default_factory=list)
    backend: Any = None
    model: Any = None
    executor: Any = None


class SolveContext:
    """Per-solve context: the running deadline and coarse event reporting."""

    def __init__(self, stack: Stack, deadline: Deadline) -> None:
        self.stack = stack
        self.deadline = deadline
        self.incumbents: list[tuple[float, str, float]] = []

    def report_incumbent(self, objective: float, source: str) -> None:
        """Record a new incumbent and fire ``maneuver_incumbent`` (never per node)."""
        self.incumbents.append((objective, source, self.deadline.elapsed()))
        self.stack.host.hook.maneuver_incumbent(stack=self.stack, objective=objective,
                                                source=source)


def named_stacks(host: PluginHost) -> dict[str, tuple[str, str]]:
    """Every shipped stack: ``name -> (problem, TOML text)``."""
    stacks: dict[str, tuple[str, str]] = {}
    for entry in host.registry.entries("problem"):
        spec = entry.spec
        package = getattr(spec, "stacks_package", None)
        if not package:
            continue
        folder = importlib.resources.files(package)
        for item in sorted(folder.iterdir(), key=lambda p: p.name):
            if not item.name.endswith(".toml"):
                continue
            stem = item.name[: -len(".toml")]
            text = item.read_text(encoding="utf-8")
            stacks[f"{spec.name}/{stem}"] = (spec.name, text)
            if stem == getattr(spec, "default_stack", "default"):
                stacks[spec.name] = (spec.name, text)
    return stacks


def resolve_stack(name_or_path: str | Path, host: PluginHost) -> StackConfig:
    """A stack by shipped name (``itinerary/dp``, ``itinerary``) or by file path."""
    text = str(name_or_path)
    path = Path(text)
    if text.endswith(".toml") or path.is_file():
        return load_stack_file(path)
    stacks = named_stacks(host)
    if text in stacks:
        _, toml_text = stacks[text]
        return parse_stack_text(toml_text, f"stack {text}")
    known = sorted(stacks)
    raise UnknownComponentError("stack", text, known, suggestion=suggest(text, known))


class Stack:
    """An assembled solver stack, ready to solve instances of its problem."""

    def __init__(self, config: StackConfig, host: PluginHost) -> None:
        self.config = config
        self.host = host
        registry = host.registry
        self.problem = registry.problem(config.problem)
        solver_spec = registry.solver(config.solver.name, problem=config.problem)
        self.solver_spec = solver_spec
        uses = set(solver_spec.uses)
        for kind, choice in (("bound", config.bound), ("backend", config.backend),
                             ("model", config.model)):
            if choice is not None and kind not in uses:
                raise ConfigError(
                    f"solver {solver_spec.name!r} takes no {kind} (it uses: "
                    f"{', '.join(sorted(uses)) or 'nothing'})",
                    source=config.source, field=kind)
        if config.heuristics and "heuristics" not in uses:
            raise ConfigError(f"solver {solver_spec.name!r} takes no heuristics",
                              source=config.source, field="heuristics")
        if config.backend is not None and solver_spec.backend_capability:
            backend_spec = registry.backend(config.backend.name, problem=config.problem)
            needed = solver_spec.backend_capability
            if backend_spec.capability != needed:
                fitting = [e.spec.name for e in registry.entries("backend")
                           if getattr(e.spec, "capability", "") == needed]
                raise ConfigError(
                    f"solver {solver_spec.name!r} needs a {needed} backend, not a "
                    f"{backend_spec.capability or 'other'} one; {needed} backends: "
                    f"{', '.join(fitting)}",
                    source=config.source, field="backend.name", value=backend_spec.name)
        self.components = SolverComponents(
            bound=self._build("bound", config.bound),
            heuristics=[self._build("heuristic", h) for h in config.heuristics],
            backend=self._build("backend", config.backend),
            model=self._build("model", config.model),
            executor=self._build("executor", config.executor),
        )
        solver_config = build_options(solver_spec.config, config.solver.options,
                                      source=config.source, table="solver")
        self.solver = solver_spec.factory(solver_config, self.components)

    def _build(self, kind: str, choice: ComponentChoice | None) -> Any:
        if choice is None:
            return None
        problem = None if kind == "executor" else self.config.problem
        spec = self.host.registry.lookup(kind, choice.name, problem=problem)
        options = build_options(spec.config, choice.options, source=self.config.source,
                                table=choice.table)
        return spec.factory(options)

    @property
    def name(self) -> str:
        """The solver's name (what results report)."""
        return self.solver_spec.name

    def solve(self, instance: Any, budget: Budget | None = None) -> Result:
        """Solve one instance within the stack's budget (``budget`` overrides it)."""
        effective = self.config.budget.merged(budget)
        deadline = effective.start()
        context = SolveContext(self, deadline)
        self.host.hook.maneuver_solve_start(stack=self, instance=instance)
        started = time.perf_counter()
        result = self.solver.solve(instance, context)
        result.stats.setdefault("total_seconds", time.perf_counter() - started)
        if result.solver is None:
            result.solver = self.name
        self.host.hook.maneuver_solve_finish(stack=self, instance=instance, result=result)
        return result


def load_stack(name_or_path: str | Path = "itinerary", host: PluginHost | None = None,
               budget: Budget | None = None) -> Stack:
    """Resolve and assemble a stack (a fresh plugin host when none is given)."""
    host = host or build_plugin_host()
    config = resolve_stack(name_or_path, host).with_budget(budget)
    return Stack(config, host)
