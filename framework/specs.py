"""Component specifications: what a plugin hands the host for each component.

A spec names the component, says how to build it (``factory``), which options it
takes (a config dataclass, validated against stack files), which problems it
``applies_to``, which modules it ``requires`` and the extra that installs them.
Specs are plain data; building components is the stack's job
(:mod:`maneuver.stack`).
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, ClassVar


@dataclass(frozen=True)
class NoOptions:
    """Config of a component that takes no options."""


@dataclass(frozen=True, kw_only=True)
class ComponentSpec:
    """Common part of every registrable component.

    ``factory`` is called as ``factory(config)`` for bounds, heuristics, backends,
    models and executors, and as ``factory(config, components)`` for solvers.
    """

    kind: ClassVar[str] = "component"

    name: str
    factory: Callable[..., Any]
    config: type = NoOptions
    applies_to: tuple[str, ...] = ()
    requires: tuple[str, ...] = ()
    extra: str | None = None
    summary: str = ""

    def missing_modules(self) -> list[str]:
        """Required modules that cannot be imported here (cvxpy's REQUIRED_MODULES idea)."""
        missing = []
        for module in self.requires:
            try:
                found = importlib.util.find_spec(module) is not None
            except (ImportError, ValueError):
                found = False
            if not found:
                missing.append(module)
        return missing

    @property
    def available(self) -> bool:
        """True when every required module is importable."""
        return not self.missing_modules()

    def applies(self, problem: str) -> bool:
        """True when the component can serve ``problem`` (empty ``applies_to``: any)."""
        return not self.applies_to or problem in self.applies_to


@dataclass(frozen=True, kw_only=True)
class SolverSpec(ComponentSpec):
    """A solver or engine: builds an object with ``solve(instance, context) -> Result``.

    ``uses`` lists the component kinds the solver accepts from a stack
    (``"bound"``, ``"heuristics"``, ``"backend"``, ``"model"``); a stack naming any
    other kind for this solver is an error rather than a silently ignored table.
    """

    kind: ClassVar[str] = "solver"
    uses: tuple[str, ...] = ()
    backend_capability: str = ""
    exact: bool = True


@dataclass(frozen=True, kw_only=True)
class BoundSpec(ComponentSpec):
    """An admissible lower bound (never above the optimum: see maneuver.testing)."""

    kind: ClassVar[str] = "bound"


@dataclass(frozen=True, kw_only=True)
class HeuristicSpec(ComponentSpec):
    """A primal heuristic giving initial incumbents (upper bounds)."""

    kind: ClassVar[str] = "heuristic"


@dataclass(frozen=True, kw_only=True)
class BackendSpec(ComponentSpec):
    """A backend for leaves or subproblems (MILP, SAT, difference constraints...).

    ``capability`` names the interface the backend object offers (``"milp"``: a MILP
    modeling backend; ``"dtn"``: ``solve(dtn, deadline)`` on disjunctive temporal
    networks); a solver states the capability it needs (``SolverSpec.backend_capability``)
    and a stack pairing it with another kind of backend is refused.
    """

    kind: ClassVar[str] = "backend"
    capability: str = ""


@dataclass(frozen=True, kw_only=True)
class ModelSpec(ComponentSpec):
    """A learned model (GCN, MPNN...) loaded from a checkpoint."""

    kind: ClassVar[str] = "model"


@dataclass(frozen=True, kw_only=True)
class ExecutorSpec(ComponentSpec):
    """Where batches of independent jobs run (:mod:`maneuver.executor`)."""

    kind: ClassVar[str] = "executor"


@dataclass(frozen=True, kw_only=True)
class BenchmarkSpec(ComponentSpec):
    """A benchmark behind ``maneuver bench NAME``.

    ``factory(config)`` is unused; ``add_arguments(parser)`` declares CLI options and
    ``run(args, host) -> int`` runs it and returns an exit code.
    """

    kind: ClassVar[str] = "benchmark"
    add_arguments: Callable[[Any], None] = lambda parser: None
    run: Callable[[Any, Any], int] = lambda args, host: 0


@dataclass(frozen=True, kw_only=True)
class CommandSpec(ComponentSpec):
    """A top-level CLI command a plugin adds (``maneuver NAME ...``).

    ``factory(config)`` is unused; ``add_arguments(parser)`` declares its options and
    ``run(args, host) -> int`` runs it and returns an exit code.
    """

    kind: ClassVar[str] = "command"
    factory: Callable[..., Any] = lambda config: None
    add_arguments: Callable[[Any], None] = lambda parser: None
    run: Callable[[Any, Any], int] = lambda args, host: 0


@dataclass(frozen=True, kw_only=True)
class ProblemSpec(ComponentSpec):
    """A problem definition.

    - ``load_instance(*paths)``: parse and validate instance files (one mission file,
      or several files the problem documents) into an instance object; or
      ``load_instances(*paths)``: into a list of instances, for file formats that
      hold many (``maneuver solve`` then prints one result per line).
    - ``stacks_package``: importable package whose ``*.toml`` files are the named
      stacks ``<problem>/<file stem>``; ``default_stack`` is the stem used for the
      bare problem name.
    - ``format_result(instance, result) -> str``: the human-readable answer.
    - ``add_generate_arguments(parser)`` / ``generate(args) -> int``: ``maneuver
      generate <problem>``.
    - ``demo(args, host) -> int``: ``maneuver demo <problem>``.
    """

    kind: ClassVar[str] = "problem"
    factory: Callable[..., Any] = lambda config: None
    load_instance: Callable[..., Any] = lambda *paths: None
    load_instances: Callable[..., list[Any]] | None = None
    stacks_package: str | None = None
    default_stack: str = "default"
    format_result: Callable[[Any, Any], str] = lambda instance, result: str(result)
    add_generate_arguments: Callable[[Any], None] | None = None
    generate: Callable[[Any], int] | None = None
    demo: Callable[[Any, Any], int] | None = None


SPEC_KINDS: dict[str, type[ComponentSpec]] = {
    spec.kind: spec
    for spec in (ProblemSpec, SolverSpec, BoundSpec, HeuristicSpec, BackendSpec, ModelSpec,
                 ExecutorSpec, BenchmarkSpec, CommandSpec)
}


@dataclass
class Registered:
    """A spec together with the plugin that registered it."""

    spec: ComponentSpec
    plugin: str
    distribution: str | None = None


def ensure_specs(value: Iterable[Any] | None, expected: type[ComponentSpec],
                 plugin: str) -> list[ComponentSpec]:
    """Check a hook's return value is an iterable of ``expected`` specs."""
    if value is None:
        return []
    specs = list(value)
    for spec in specs:
        if not isinstance(spec, expected):
            raise TypeError(
                f"plugin {plugin!r} returned {type(spec).__name__} from a "
                f"{expected.kind} registration hook; expected {expected.__name__}"
            )
    return specs
