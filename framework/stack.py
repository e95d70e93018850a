"""Assembling a stack from its configuration, and the single path of a solve.

``StackConfig + registries -> Stack``; ``Stack.solve(instance, budget) -> Result``.
The CLI, the Python API and the benchmarks all go through :meth:`Stack.solve`.
"""

from __future__ import annotations

import importlib.resources
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from maneuver.budget import Budget, Deadline
from maneuver.config import (
    ComponentChoice,
    StackConfig,
    component_tables,
    load_stack_file,
    parse_stack_text,
)
from maneuver.errors import (
    ApiUsageError,
    ConfigError,
    PluginError,
    UnknownComponentError,
)
from maneuver.executors import build_executor
from maneuver.options import build_options
from maneuver.plugin_host import PluginHost, build_plugin_host
from maneuver.protocols import Executor
from maneuver.registry import suggest
from maneuver.result import Result
from maneuver.specs import (
    CAPABILITY_INTERFACES,
    BackendSpec,
    ComponentSpec,
    GuidanceSpec,
    ProblemSpec,
    SolverSpec,
    stack_tables,
)


class SolverComponents:
    """The components a stack hands its solver (engines hold direct references).

    One attribute per stack table a solver may use (``bound``, ``heuristics``,
    ``backend``, ``model``, and any kind declared later in :mod:`maneuver.specs`):
    the built object, ``None`` when the stack names none, or a list for an array of
    tables such as ``[[heuristics]]``.
    """

    def __init__(self, built: dict[str, Any] | None = None, **by_table: Any) -> None:
        self._built = {**(built or {}), **by_table}
        self._tables = component_tables()

    def __getattr__(self, table: str) -> Any:
        if table.startswith("_"):
            raise AttributeError(table)
        tables = self._tables
        if table not in tables:
            raise AttributeError(f"no component table {table!r}; tables: {', '.join(tables)}")
        return self._built.get(table, [] if tables[table] else None)


class SolveContext:
    """Per-solve context: the running deadline and coarse event reporting."""

    def __init__(self, stack: Stack, deadline: Deadline) -> None:
        self.stack = stack
        self.deadline = deadline
        self.incumbents: list[tuple[float, str, float]] = []

    def report_incumbent(self, objective: float, source: str) -> None:
        """Record a new incumbent and fire ``maneuver_incumbent`` (never per node)."""
        self.incumbents.append((objective, source, self.deadline.elapsed()))
        fire_event(self.stack.host, "maneuver_incumbent", stack=self.stack,
                   objective=objective, source=source)


def fire_event(host: PluginHost, hook_name: str, **kwargs: Any) -> None:
    """Call the event hook ``hook_name`` of every plugin, each on its own: a plugin
    whose hook raises is reported once (one line on standard error) and the solve goes
    on; with ``MANEUVER_STRICT_PLUGINS=1`` (``host.strict``) it is a
    :class:`~maneuver.errors.PluginError`."""
    caller = getattr(host.hook, hook_name)
    impls = caller.get_hookimpls()
    if any(getattr(impl, "hookwrapper", False) or getattr(impl, "wrapper", False)
           for impl in impls):
        groups: list[tuple[str, Any]] = [("a hook wrapper", lambda: caller(**kwargs))]
    else:  # pluggy's order: last registered first
        groups = [(host.manager.get_name(impl.plugin) or repr(impl.plugin),
                   lambda impl=impl: impl.function(
                       **{name: kwargs[name] for name in impl.argnames}))
                  for impl in reversed(impls)]
    for plugin_name, call in groups:
        try:
            call()
        except (Exception, SystemExit) as exc:  # KeyboardInterrupt still stops the solve
            message = (f"plugin {plugin_name!r}: event hook {hook_name} failed: "
                       f"{type(exc).__name__}: {exc}").replace("\n", " ")
            if getattr(host, "strict", False):
                raise PluginError(message) from exc
            reported = host.event_failures
            if plugin_name not in reported:
                reported.add(plugin_name)
                print(f"maneuver: warning: {message} (reported once per plugin)",
                      file=sys.stderr)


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


def stack_aliases(host: PluginHost) -> dict[str, str]:
    """``alias -> stack`` of the shipped stacks that are another stack under a second
    name: a problem's name stands for its default stack (``itinerary`` is
    ``itinerary/default``, ``dtnu`` is ``dtnu/ts``)."""
    aliases: dict[str, str] = {}
    for entry in host.registry.entries("problem"):
        spec = entry.spec
        if not getattr(spec, "stacks_package", None):
            continue
        target = f"{spec.name}/{getattr(spec, 'default_stack', 'default')}"
        aliases[spec.name] = target
    stacks = named_stacks(host)
    return {alias: target for alias, target in aliases.items()
            if alias in stacks and target in stacks}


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
    """An assembled solver stack, ready to solve instances of its problem.

    Assembly checks everything a stack file can get wrong before any solve: unknown
    names and options, tables the solver does not use, a backend lacking a
    capability the solver needs, a model-guided component without a ``[model]`` (or
    with a model of another architecture), an unknown executor.
    """

    def __init__(self, config: StackConfig, host: PluginHost) -> None:
        self.config = config
        self.host = host
        registry = host.registry
        self.problem = registry.get(ProblemSpec, config.problem)
        self.solver_spec = registry.get(SolverSpec, config.solver.name, problem=config.problem)
        self._check_tables()
        backend_choice = self._backend_choice()
        model = self._build_model()
        built: dict[str, Any] = {}
        for table, is_array in component_tables().items():
            if not stack_tables()[table].solver_component or table == "model":
                continue
            chosen = [backend_choice] if table == "backend" and backend_choice else \
                list(self.config.many(table))
            objects = [self._build(table, choice, model) for choice in chosen]
            built[table] = objects if is_array else (objects[0] if objects else None)
        built["model"] = model
        self.components = SolverComponents(built)
        self.executor_spec = self._executor_spec()
        solver_config = build_options(self.solver_spec.config, config.solver.options,
                                      source=config.source, table="solver")
        self.solver = self.solver_spec.factory(solver_config, self.components)

    # -- assembly checks ------------------------------------------------------

    def _check_tables(self) -> None:
        """Every table names a component the solver (or a component) takes."""
        uses = set(self.solver_spec.uses)
        for table in self.config.choices:
            if not stack_tables()[table].solver_component or table in uses:
                continue
            if table == "model" and self._model_users():
                continue
            raise ConfigError(
                f"solver {self.solver_spec.name!r} takes no {table} (it uses: "
                f"{', '.join(sorted(uses)) or 'nothing'})",
                source=self.config.source, field=table)

    def _spec_of(self, table: str, choice: ComponentChoice) -> ComponentSpec:
        problem = None if table == "executor" else self.config.problem
        return self.host.registry.lookup(stack_tables()[table].kind, choice.name,
                                         problem=problem)

    def _model_users(self) -> list[tuple[ComponentChoice, ComponentSpec]]:
        """The chosen components whose spec says they are guided by a model."""
        users = []
        for table, choices in self.config.choices.items():
            if not stack_tables()[table].solver_component or table == "model":
                continue
            for choice in choices:
                spec = self._spec_of(table, choice)
                if getattr(spec, "uses_model", False):
                    users.append((choice, spec))
        return users

    def _backend_choice(self) -> ComponentChoice | None:
        """The stack's backend, or the solver's default one; refused when it lacks a
        capability the solver needs."""
        needed = self.solver_spec.backend_capabilities
        choice = self.config.one("backend")
        if choice is None and self.solver_spec.default_backend:
            choice = ComponentChoice(self.solver_spec.default_backend, {}, "backend")
        if choice is None:
            if needed:
                raise ConfigError(
                    f"solver {self.solver_spec.name!r} needs a backend with "
                    f"{', '.join(needed)}; name one in [backend]",
                    source=self.config.source, field="backend")
            return None
        spec = self._spec_of("backend", choice)
        assert isinstance(spec, BackendSpec)
        missing = [c for c in needed if c not in spec.capabilities]
        if missing:
            fitting = [e.spec.name for e in self.host.registry.entries("backend")
                       if set(needed) <= set(getattr(e.spec, "capabilities", ()))
                       and e.spec.applies(self.config.problem)]
            raise ConfigError(
                f"solver {self.solver_spec.name!r} needs a backend with "
                f"{', '.join(needed)}; {spec.name!r} lacks {', '.join(missing)} "
                f"(it offers: {', '.join(spec.capabilities) or 'nothing'}); backends that "
                f"fit: {', '.join(fitting) or 'none registered'}",
                source=self.config.source, field="backend.name", value=spec.name)
        return choice

    def _build_model(self) -> Any:
        """Load the ``[model]`` once (``None`` without one), after checking that every
        model-guided component has one of an architecture it accepts."""
        choice = self.config.one("model")
        users = self._model_users()
        if choice is None:
            if users:
                user = users[0][0]
                raise ConfigError(
                    f"{user.table} {user.name!r} is guided by a learned model; name one in "
                    "[model] (see 'maneuver plugins' for the models)",
                    source=self.config.source, field="model")
            return None
        spec = self._spec_of("model", choice)
        architecture = getattr(spec, "architecture", "")
        for user, user_spec in users:
            accepted = getattr(user_spec, "model_architectures", ())
            if accepted and architecture not in accepted:
                raise ConfigError(
                    f"{user.table} {user.name!r} takes a model of architecture "
                    f"{', '.join(accepted)}, not {architecture or 'unknown'!r}",
                    source=self.config.source, field="model.name", value=choice.name)
        options = build_options(spec.config, choice.options, source=self.config.source,
                                table=choice.table)
        return spec.factory(options)

    def _executor_spec(self) -> ComponentSpec | None:
        choice = self.config.one("executor")
        if choice is None:
            return None
        spec = self._spec_of("executor", choice)
        build_options(spec.config, choice.options, source=self.config.source,
                      table=choice.table)
        return spec

    def _build(self, table: str, choice: ComponentChoice, model: Any) -> Any:
        spec = self._spec_of(table, choice)
        options = build_options(spec.config, choice.options, source=self.config.source,
                                table=choice.table)
        if getattr(spec, "uses_model", False):
            built = spec.factory(options, model)
        else:
            built = spec.factory(options)
        self._check_interface(table, choice, spec, built)
        return built

    def _check_interface(self, table: str, choice: ComponentChoice, spec: ComponentSpec,
                         built: Any) -> None:
        """A built component has the interface its kind or capability promises: a bound
        or heuristic can be prepared; a backend implements the interface of every
        capability the solver needs (declared with ``declare_capability``)."""
        if isinstance(spec, GuidanceSpec) and not callable(getattr(built, "prepare", None)):
            raise PluginError(f"{table} {choice.name!r} (from its plugin) has no "
                              "prepare(prepared_instance) method; bounds and heuristics "
                              "are prepared once per instance (maneuver.protocols)")
        if not isinstance(spec, BackendSpec):
            return
        for capability in self.solver_spec.backend_capabilities:
            interface = CAPABILITY_INTERFACES.get(capability)
            if interface is not None and not isinstance(built, interface):
                raise PluginError(
                    f"backend {choice.name!r} declares capability {capability!r} but its "
                    f"object ({type(built).__name__}) does not implement "
                    f"{interface.__module__}.{interface.__name__}")

    # -- solving --------------------------------------------------------------

    @property
    def name(self) -> str:
        """The solver's name (what results report)."""
        return self.solver_spec.name

    def check_instance(self, instance: Any) -> None:
        """Refuse an instance that uses a feature the stack's solver does not support
        (``ProblemSpec.instance_features`` against ``SolverSpec.supports``), naming the
        feature and the solvers of the problem that support it; nothing is solved."""
        features_of = self.problem.instance_features
        if features_of is None:
            return
        missing = [f for f in features_of(instance) if f not in self.solver_spec.supports]
        if not missing:
            return
        able = [entry.spec.name for entry in self.host.registry.entries("solver")
                if set(missing) <= set(entry.spec.supports)
                and entry.spec.applies(self.problem.name)]
        hint = (f"; solvers that do: {', '.join(sorted(able))}" if able
                else "; no installed solver does")
        raise ConfigError(f"solver {self.name!r} cannot express {', '.join(missing)} "
                          f"(it supports: {', '.join(self.solver_spec.supports) or 'none'})"
                          f"{hint}", source=self.config.source, field="solver",
                          value=self.name)

    def solve(self, instance: Any, budget: Budget | None = None) -> Result:
        """Solve one instance within the stack's budget (``budget`` overrides it)."""
        _check_budget(budget)
        self.check_instance(instance)
        effective = self.config.budget.merged(budget)
        deadline = effective.start()
        context = SolveContext(self, deadline)
        fire_event(self.host, "maneuver_solve_start", stack=self, instance=instance)
        started = time.perf_counter()
        result = self.solver.solve(instance, context)
        if not isinstance(result, Result):
            raise PluginError(f"solver {self.name!r} returned a {type(result).__name__}, "
                              "not a maneuver.Result")
        result.stats.setdefault("total_seconds", time.perf_counter() - started)
        if result.solver is None:
            result.solver = self.name
        if result.status not in self.problem.statuses:
            raise PluginError(
                f"solver {self.name!r} returned status {str(result.status)!r}, which problem "
                f"{self.problem.name!r} does not declare ({', '.join(self.problem.statuses)})")
        fire_event(self.host, "maneuver_solve_finish", stack=self, instance=instance,
                   result=result)
        return result

    def executor(self) -> Executor | None:
        """The stack's ``[executor]`` (``None`` without one), built from the registry."""
        choice = self.config.one("executor")
        if choice is None:
            return None
        return build_executor(self.host, choice.name, choice.options,
                              source=self.config.source, defaults={"progress": False})

    def solve_many(self, instances: Sequence[Any], budget: Budget | None = None,
                   executor: Executor | None = None) -> Iterator[tuple[int, Result]]:
        """Solve independent instances, yielding ``(index, result)`` as each finishes.

        They run on ``executor``, else on the stack's ``[executor]``, else one after
        the other in this process.  On an executor each job rebuilds this stack from
        its configuration in the worker (once per worker process).
        """
        _check_budget(budget)
        for instance in instances:  # refuse before any work (Stack.check_instance)
            self.check_instance(instance)
        executor = executor or self.executor()
        if executor is None:
            for index, instance in enumerate(instances):
                yield index, self.solve(instance, budget)
            return
        jobs = [(self.config, instance, budget) for instance in instances]
        _worker_stack[:] = [self]  # in-process and forked workers reuse this assembly
        yield from executor.imap_unordered(solve_job, jobs, label="solve")


_worker_stack: list[Stack] = []


def solve_job(job: tuple[StackConfig, Any, Budget | None]) -> Result:
    """One solve of :meth:`Stack.solve_many`, in whatever process the executor picked
    (the stack is assembled once per process and reused)."""
    config, instance, budget = job
    if not _worker_stack or _worker_stack[0].config != config:
        _worker_stack[:] = [Stack(config, build_plugin_host())]
    return _worker_stack[0].solve(instance, budget)


def _check_budget(budget: Any) -> None:
    if budget is not None and not isinstance(budget, Budget):
        raise ApiUsageError("expected a maneuver.Budget or None (e.g. "
                            "maneuver.Budget(time_limit=5))", field="budget", value=budget)


_STACKS_FROM_TEXT: dict[str, Stack] = {}


def stack_from_text(text: str, source: str, host: PluginHost | None = None) -> Stack:
    """The stack of a TOML ``text`` (``source`` names it in errors), assembled once per
    process: benchmarks hand their stacks to worker processes as text, and a worker
    that solves many missions with one stack builds it (and loads its model) once."""
    stack = _STACKS_FROM_TEXT.get(text)
    if stack is None:
        stack = Stack(parse_stack_text(text, source), host or build_plugin_host())
        _STACKS_FROM_TEXT[text] = stack
    return stack


def load_stack(name_or_path: str | Path, host: PluginHost | None = None,
               budget: Budget | None = None) -> Stack:
    """Resolve and assemble a stack (a fresh plugin host when none is given).

    Arguments of the wrong type are an :class:`~maneuver.errors.ApiUsageError`
    (a ``ConfigError``), with a one-line message."""
    if not isinstance(name_or_path, str | Path) or not str(name_or_path):
        raise ApiUsageError("expected a stack name ('itinerary/dp', see 'maneuver stacks') "
                            "or the path of a stack TOML file", field="name_or_path",
                            value=name_or_path)
    if host is not None and not isinstance(host, PluginHost):
        raise ApiUsageError("expected a maneuver.PluginHost or None", field="host",
                            value=host)
    _check_budget(budget)
    host = host or build_plugin_host()
    config = resolve_stack(name_or_path, host).with_budget(budget)
    return Stack(config, host)
