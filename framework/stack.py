"""Assembling a stack from its configuration, and the single path of a solve.

``StackConfig + registries -> Stack``; ``Stack.solve(instance, budget) -> Result``.
The CLI, the Python API and the benchmarks all go through :meth:`Stack.solve`.
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from maneuver.budget import Budget
from maneuver.config import ComponentChoice, StackConfig, component_tables, parse_stack_text
from maneuver.errors import ApiUsageError, ConfigError, PluginError
from maneuver.events import fire_event
from maneuver.executors import build_executor
from maneuver.named_stacks import named_stacks, resolve_stack, stack_aliases
from maneuver.options import build_options
from maneuver.plugin_host import PluginHost, build_plugin_host
from maneuver.protocols import Executor
from maneuver.result import Result
from maneuver.solve_context import SolveContext, SolverComponents
from maneuver.specs import (
    BackendSpec,
    CapabilitySpec,
    ComponentSpec,
    GuidanceSpec,
    ProblemSpec,
    SolverSpec,
    stack_tables,
)

#: The public names of this module; the events, named stacks and solve context live
#: in their own modules and are reachable from here as before.
__all__ = ["SolveContext", "SolverComponents", "Stack", "fire_event", "load_stack",
           "named_stacks", "resolve_stack", "solve_job", "stack_aliases", "stack_from_text"]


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
        self.substitutions: list[str] = []
        """One line per component replaced by its ``fallback`` (its extra is absent)."""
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
                [self._installed(table, choice) for choice in self.config.many(table)]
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

    def _installed(self, table: str, choice: ComponentChoice) -> ComponentChoice:
        """``choice``, or its ``fallback`` when the modules ``choice`` requires are not
        installed (recorded in :attr:`substitutions`, which every result reports)."""
        if choice.fallback is None:
            return choice
        spec = self.host.registry.lookup(stack_tables()[table].kind, choice.name,
                                         problem=self.config.problem, check_available=False)
        missing = spec.missing_modules()
        if not missing:
            return choice
        substitute = ComponentChoice(choice.fallback, {}, choice.table)
        self._spec_of(table, substitute)  # the fallback must exist and be installed
        install = f" (pip install 'maneuver[{spec.extra}]')" if spec.extra else ""
        line = (f"{table} {choice.name!r} needs module {missing[0]!r}{install}: "
                f"{choice.fallback!r} runs instead")
        if line not in self.substitutions:
            self.substitutions.append(line)
        return substitute

    def _model_users(self) -> list[tuple[ComponentChoice, ComponentSpec]]:
        """The chosen components whose spec says they are guided by a model."""
        users = []
        for table, choices in self.config.choices.items():
            if not stack_tables()[table].solver_component or table == "model":
                continue
            for chosen in choices:
                choice = self._installed(table, chosen)
                spec = self._spec_of(table, choice)
                if getattr(spec, "uses_model", False):
                    users.append((choice, spec))
        return users

    def _backend_choice(self) -> ComponentChoice | None:
        """The stack's backend, or the solver's default one; refused when it lacks a
        capability the solver needs."""
        needed = self.solver_spec.backend_capabilities
        choice = self.config.one("backend")
        if choice is not None:
            choice = self._installed("backend", choice)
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
        capability the solver needs (each a registered :class:`~maneuver.specs.CapabilitySpec`)."""
        if isinstance(spec, GuidanceSpec) and not callable(getattr(built, "prepare", None)):
            raise PluginError(f"{table} {choice.name!r} (from its plugin) has no "
                              "prepare(prepared_instance) method; bounds and heuristics "
                              "are prepared once per instance (maneuver.protocols)")
        if not isinstance(spec, BackendSpec):
            return
        declared = {entry.spec.name: entry.spec
                    for entry in self.host.registry.entries(CapabilitySpec.kind)}
        for capability in self.solver_spec.backend_capabilities:
            if capability not in declared:
                continue
            interface = declared[capability].interface()
            if not isinstance(built, interface):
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
        if self.substitutions:
            result.stats.setdefault("substitutions", list(self.substitutions))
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
        _remember(self)  # in-process and forked workers reuse this assembly
        yield from executor.imap_unordered(solve_job, jobs, label="solve")


#: Stacks assembled in this process, most recent first: a worker that solves many
#: jobs with one stack builds it (and loads its model) once.
_ASSEMBLED: list[Stack] = []
_ASSEMBLED_KEPT = 32


def _remember(stack: Stack) -> Stack:
    if stack in _ASSEMBLED:
        _ASSEMBLED.remove(stack)
    _ASSEMBLED.insert(0, stack)
    del _ASSEMBLED[_ASSEMBLED_KEPT:]
    return stack


def _assembled(config: StackConfig, host: PluginHost | None) -> Stack:
    """The stack of ``config`` assembled once per process (and kept while used)."""
    for stack in _ASSEMBLED:
        if stack.config == config:
            return _remember(stack)
    return _remember(Stack(config, host or build_plugin_host()))


def solve_job(job: tuple[StackConfig, Any, Budget | None]) -> Result:
    """One solve of :meth:`Stack.solve_many`, in whatever process the executor picked
    (the stack is assembled once per process and reused)."""
    config, instance, budget = job
    return _assembled(config, None).solve(instance, budget)


def _check_budget(budget: Any) -> None:
    if budget is not None and not isinstance(budget, Budget):
        raise ApiUsageError("expected a maneuver.Budget or None (e.g. "
                            "maneuver.Budget(time_limit=5))", field="budget", value=budget)


def stack_from_text(text: str, source: str, host: PluginHost | None = None) -> Stack:
    """The stack of a TOML ``text`` (``source`` names it in errors), assembled once per
    process: benchmarks hand their stacks to worker processes as text, and a worker
    that solves many missions with one stack builds it (and loads its model) once."""
    return _assembled(parse_stack_text(text, source), host)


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
