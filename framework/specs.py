"""Component specifications: what a plugin hands the host for each component.

A spec names the component, says how to build it (``factory``), which options it
takes (a config dataclass, validated against stack files), which problems it
``applies_to``, which modules it ``requires`` and the extra that installs them.
Specs are plain data; building components is the stack's job
(:mod:`maneuver.stack`).
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, ClassVar, Self, TypeVar


@dataclass(frozen=True)
class NoOptions:
    """Config of a component that takes no options."""


@dataclass(frozen=True)
class Lazy:
    """A reference ``"package.module:name"`` imported when first used.

    Registration must stay cheap: every command (``maneuver --help`` included) loads
    every plugin's specs, and a plugin that imports its solvers at that point pulls
    numpy, scipy and friends into commands that never solve anything.  A spec field
    that takes a callable (``factory``, ``load_instance``, ``run``...) or a config
    class takes a :class:`Lazy` instead: calling it imports the target and calls it;
    :func:`resolve` gives the target itself (what :func:`maneuver.options.build_options`
    does with a config).
    """

    target: str

    def __post_init__(self) -> None:
        module, _, name = self.target.partition(":")
        if not module or not name:
            raise ValueError(f"a lazy reference is 'package.module:name', got {self.target!r}")

    def resolve(self) -> Any:
        """Import the module and return the named object (cached by ``sys.modules``)."""
        module, _, name = self.target.partition(":")
        found: Any = importlib.import_module(module)
        for part in name.split("."):
            found = getattr(found, part)
        return found

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self.resolve()(*args, **kwargs)

    def __repr__(self) -> str:
        return f"Lazy({self.target!r})"


def lazy(target: str) -> Lazy:
    """Shorthand for :class:`Lazy` (``factory=lazy("my_plugin.solver:MySolver")``)."""
    return Lazy(target)


def lazy_under(package: str) -> Callable[[str], Lazy]:
    """:func:`lazy` for targets under one package: a plugin names its own modules
    without repeating its package (``ref = lazy_under("my_plugin")``, then
    ``ref("solver:MySolver")`` is ``lazy("my_plugin.solver:MySolver")``)."""

    def under(target: str) -> Lazy:
        return Lazy(f"{package}.{target}")

    return under


def resolve(value: Any) -> Any:
    """``value`` itself, or the object a :class:`Lazy` names."""
    return value.resolve() if isinstance(value, Lazy) else value


#: Every component kind, in declaration order: ``kind -> spec class`` (filled by
#: :func:`component_kind`; the registry, the registration hooks and the stack tables
#: are all derived from it).
SPEC_KINDS: dict[str, type[ComponentSpec]] = {}

SpecClass = TypeVar("SpecClass", bound="type[ComponentSpec]")


def component_kind(cls: SpecClass) -> SpecClass:
    """Declare a component kind: its spec class is the only place to write.

    The class states ``kind`` (singular name), ``plural`` (the registration hook is
    ``maneuver_register_<plural>``, documented by the class docstring) and, for kinds
    a stack file selects, ``stack_table`` (the TOML key), ``stack_many`` (an
    array of tables, in order, such as ``[[heuristics]]``) and ``solver_component``
    (whether the built object is handed to the solver; not for the solver itself or
    the executor).
    """
    SPEC_KINDS[cls.kind] = cls
    return cls


@dataclass(frozen=True, kw_only=True)
class ComponentSpec:
    """Common part of every registrable component.

    ``factory`` is called as ``factory(config)`` for bounds, heuristics, backends,
    models and executors (``factory(config, model)`` when ``uses_model``), and as
    ``factory(config, components)`` for solvers.
    """

    kind: ClassVar[str] = "component"
    plural: ClassVar[str] = "components"
    stack_table: ClassVar[str | None] = None
    stack_many: ClassVar[bool] = False
    solver_component: ClassVar[bool] = True

    name: str
    factory: Callable[..., Any]
    config: type | Lazy = NoOptions
    applies_to: tuple[str, ...] = ()
    requires: tuple[str, ...] = ()
    extra: str | None = None
    summary: str = ""

    @classmethod
    def hook_name(cls) -> str:
        """The registration hook that returns specs of this kind."""
        return f"maneuver_register_{cls.plural}"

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
class GuidanceSpec(ComponentSpec):
    """A component that may be guided by a learned model (bounds, heuristics).

    ``uses_model``: the stack must name a ``[model]`` and hands the loaded model to
    ``factory(config, model)``; ``model_architectures`` (optional) lists the model
    architectures the component accepts.
    """

    uses_model: bool = False
    model_architectures: tuple[str, ...] = ()


@component_kind
@dataclass(frozen=True, kw_only=True)
class ProblemSpec(ComponentSpec):
    """A problem definition.

    - ``load_instance(*paths)``: parse and validate instance files (one mission file,
      or several files the problem documents) into an instance object; or
      ``load_instances(*paths)``: into a list of instances, for file formats that
      hold many (``maneuver solve`` then prints one result per line).
    - ``recognizes(*paths) -> bool``: whether the files look like this problem's
      (read cheaply; ``maneuver solve`` without ``--stack`` uses the default stack of
      the one problem that recognizes them).
    - ``statuses``: every status its results may carry (checked by ``Stack.solve``).
    - ``stacks_package``: importable package whose ``*.toml`` files are the named
      stacks ``<problem>/<file stem>``; ``default_stack`` is the stem used for the
      bare problem name.
    - ``depends_on``: problems whose public modules (their ``public_modules``) this
      one imports; any other import of a problem package is refused by the tests.
    - ``format_result(instance, result) -> str``: the human-readable answer.
    - ``add_generate_arguments(parser)`` / ``generate(args, host) -> int``: ``maneuver
      generate <problem>``.
    - ``demo(args, host) -> int``: ``maneuver demo <problem>``.
    - ``solve_options``: which of ``maneuver solve``'s problem options the problem
      takes: ``"weight"`` (``--weight ATTR``: the edge attribute that is the cost,
      passed as ``load_instance(*paths, weight=ATTR)``), ``"plot"`` and ``"geojson"``
      (``--plot FILE`` / ``--geojson FILE``: ``check_output(kind, path)`` before the
      solve, ``write_output(kind, instance, result, path, options=..., files=...)``
      after it, with every problem option given and the files solved), ``"dem"``
      (``--dem FILE``: an elevation model for the pictures, checked by
      ``check_output("dem", path)``).  An option given
      for a problem that does not take it is refused in one line before any work.
    - ``examples_package`` / ``examples_folder``: where the problem's example files
      lie inside the package (``maneuver examples``, ``maneuver solve --example``).
    - ``instance_features(instance) -> tuple[str, ...]``: the optional features an
      instance uses beyond the plain problem (e.g. the itinerary's ``excluded_nodes``,
      ``max_crossings``); a stack whose solver does not list one in
      ``SolverSpec.supports`` refuses the instance before any work.
    """

    kind: ClassVar[str] = "problem"
    plural: ClassVar[str] = "problems"
    factory: Callable[..., Any] = lambda config: None
    load_instance: Callable[..., Any] = lambda *paths: None
    load_instances: Callable[..., list[Any]] | None = None
    recognizes: Callable[..., bool] = lambda *paths: False
    statuses: tuple[str, ...] = ("optimal", "feasible", "infeasible", "unknown")
    stacks_package: str | None = None
    default_stack: str = "default"
    examples_package: str | None = None
    examples_folder: str = "examples"
    depends_on: tuple[str, ...] = ()
    public_modules: tuple[str, ...] = ()
    format_result: Callable[[Any, Any], str] = lambda instance, result: str(result)
    add_generate_arguments: Callable[[Any], None] | None = None
    generate: Callable[[Any, Any], int] | None = None
    demo: Callable[[Any, Any], int] | None = None
    instance_features: Callable[[Any], tuple[str, ...]] | None = None
    solve_options: tuple[str, ...] = ()
    write_output: Callable[[str, Any, Any, Any], None] | None = None
    check_output: Callable[[str, Any], None] | None = None


@component_kind
@dataclass(frozen=True, kw_only=True)
class SolverSpec(ComponentSpec):
    """A solver or engine: builds an object with ``solve(instance, context) -> Result``.

    ``uses`` lists the stack tables the solver accepts (``"bound"``,
    ``"heuristics"``, ``"backend"``, ``"model"``); a stack naming any other for this
    solver is an error rather than a silently ignored table.  ``backend_capabilities``
    lists what the solver needs of its backend (``"milp"``, ``"lp_duals"``,
    ``"dtn"``...): a backend lacking one is refused when the stack is built.
    ``default_backend`` is the backend built when the stack names none.  ``exact``:
    the solver proves optimality (the test matrix of exact stacks reads it).
    ``supports``: the instance features (``ProblemSpec.instance_features``) the solver
    honours; an instance using any other is refused by ``Stack.check_instance``.
    """

    kind: ClassVar[str] = "solver"
    plural: ClassVar[str] = "solvers"
    stack_table: ClassVar[str | None] = "solver"
    solver_component: ClassVar[bool] = False
    uses: tuple[str, ...] = ()
    backend_capabilities: tuple[str, ...] = ()
    default_backend: str | None = None
    exact: bool = False
    supports: tuple[str, ...] = ()


@component_kind
@dataclass(frozen=True, kw_only=True)
class BoundSpec(GuidanceSpec):
    """A bound: ``prepare(prepared_instance)`` gives a per-node admissible lower bound
    (never above the optimum: see maneuver.testing; interface
    :class:`maneuver.protocols.Bound`)."""

    kind: ClassVar[str] = "bound"
    plural: ClassVar[str] = "bounds"
    stack_table: ClassVar[str | None] = "bound"


@component_kind
@dataclass(frozen=True, kw_only=True)
class HeuristicSpec(GuidanceSpec):
    """A heuristic: initial incumbents of exact searches (interface
    :class:`maneuver.protocols.Heuristic`)."""

    kind: ClassVar[str] = "heuristic"
    plural: ClassVar[str] = "heuristics"
    stack_table: ClassVar[str | None] = "heuristics"
    stack_many: ClassVar[bool] = True


@component_kind
@dataclass(frozen=True, kw_only=True)
class ChildOrderSpec(GuidanceSpec):
    """An order of the children of an OR node of an AND/OR search (the d-OR children
    of the DTNU search, thesis §6.2.3-§6.2.4): ``prepare(compiled_instance)`` once,
    then one call per OR node that ranks its children, most promising first.

    Its own kind, not a heuristic: a heuristic proposes incumbents, a child order
    decides which branch is explored first, and a stack names at most one
    (``[child_order]``).
    """

    kind: ClassVar[str] = "child_order"
    plural: ClassVar[str] = "child_orders"
    stack_table: ClassVar[str | None] = "child_order"


@component_kind
@dataclass(frozen=True, kw_only=True)
class BackendSpec(ComponentSpec):
    """A backend for leaves or subproblems (MILP, SAT, difference constraints...).

    ``capabilities`` names the interfaces the backend object offers (``"milp"``: a
    MILP modeling backend; ``"lp_duals"``: it also returns LP duals and reduced
    costs; ``"dtn"``: ``solve(dtn, deadline)`` on disjunctive temporal networks).
    """

    kind: ClassVar[str] = "backend"
    plural: ClassVar[str] = "backends"
    stack_table: ClassVar[str | None] = "backend"
    capabilities: tuple[str, ...] = ()


@component_kind
@dataclass(frozen=True, kw_only=True)
class CapabilitySpec(ComponentSpec):
    """A capability a backend may offer (``"milp"``, ``"lp_duals"``, ``"dtn"``).

    ``factory`` is the ``runtime_checkable`` Protocol (usually a :func:`lazy`
    reference) that the object of every backend offering the capability implements.
    Declared through the registry like any component, so the stack checks a backend
    against the interfaces its solver needs whatever modules happen to be imported;
    a capability nobody declares has no interface to check.
    """

    kind: ClassVar[str] = "capability"
    plural: ClassVar[str] = "capabilities"
    solver_component: ClassVar[bool] = False

    def interface(self) -> type:
        """The Protocol class (the lazy reference resolved)."""
        return resolve(self.factory)


@component_kind
@dataclass(frozen=True, kw_only=True)
class ModelSpec(ComponentSpec):
    """A learned model (GCN, MPNN...): ``factory(config)`` loads its checkpoint once
    per stack; components with ``uses_model`` receive the loaded object.
    ``architecture`` names the network family (checked against checkpoints and
    against the components' ``model_architectures``)."""

    kind: ClassVar[str] = "model"
    plural: ClassVar[str] = "models"
    stack_table: ClassVar[str | None] = "model"
    architecture: str = ""


@component_kind
@dataclass(frozen=True, kw_only=True)
class ExecutorSpec(ComponentSpec):
    """Where batches of independent jobs run (:mod:`maneuver.executors`)."""

    kind: ClassVar[str] = "executor"
    plural: ClassVar[str] = "executors"
    stack_table: ClassVar[str | None] = "executor"
    solver_component: ClassVar[bool] = False


@dataclass(frozen=True, kw_only=True)
class CliCommandSpec(ComponentSpec):
    """A command the CLI runs: ``factory(config)`` is unused; ``add_arguments(parser)``
    declares its options and ``run(args, host) -> int`` runs it and returns an exit code.

    Why a base and three kinds: a benchmark, a trainer and a top-level command hold the
    same fields and run the same way; they differ in where the CLI lists them
    (``maneuver bench NAME``, ``maneuver train NAME``, ``maneuver NAME``), which is what
    their registration hooks say.
    """

    factory: Callable[..., Any] = lambda config: None
    add_arguments: Callable[[Any], None] = lambda parser: None
    run: Callable[[Any, Any], int] = lambda args, host: 0

    @classmethod
    def from_module(cls, name: str, module: str, *, summary: str, **fields: Any) -> Self:
        """The spec of a command whose ``module`` defines ``add_arguments`` and ``run``,
        both as :func:`lazy` references: registering it imports nothing of the module."""
        return cls(name=name, add_arguments=lazy(f"{module}:add_arguments"),
                   run=lazy(f"{module}:run"), summary=summary, **fields)


@component_kind
@dataclass(frozen=True, kw_only=True)
class BenchmarkSpec(CliCommandSpec):
    """A benchmark behind ``maneuver bench NAME`` (fields: :class:`CliCommandSpec`)."""

    kind: ClassVar[str] = "benchmark"
    plural: ClassVar[str] = "benchmarks"


@component_kind
@dataclass(frozen=True, kw_only=True)
class TrainerSpec(CliCommandSpec):
    """The offline phase behind ``maneuver train NAME``: data generation and training of
    a learned model (thesis §1.1: trained for as long as needed on a known terrain).

    Fields: :class:`CliCommandSpec`.  A trainer shows its progress and can be
    interrupted and resumed without losing finished work.
    """

    kind: ClassVar[str] = "trainer"
    plural: ClassVar[str] = "trainers"


@component_kind
@dataclass(frozen=True, kw_only=True)
class CommandSpec(CliCommandSpec):
    """A top-level CLI command a plugin adds (``maneuver NAME ...``; fields:
    :class:`CliCommandSpec`)."""

    kind: ClassVar[str] = "command"
    plural: ClassVar[str] = "commands"


def stack_tables() -> dict[str, type[ComponentSpec]]:
    """``TOML key -> spec class`` of every kind a stack file selects."""
    return {cls.stack_table: cls for cls in SPEC_KINDS.values() if cls.stack_table}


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
