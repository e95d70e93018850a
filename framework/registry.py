"""Typed registries of component specs, with lookups that fail loudly and helpfully.

Unknown name -> "did you mean ...? known: ..."; missing optional module -> the pip
extra to install.  Never ``None``, never a silent fallback.
"""

from __future__ import annotations

import difflib
from typing import TypeVar

from maneuver.errors import MissingDependencyError, PluginError, UnknownComponentError
from maneuver.specs import (
    SPEC_KINDS,
    BackendSpec,
    BenchmarkSpec,
    BoundSpec,
    CommandSpec,
    ComponentSpec,
    ExecutorSpec,
    HeuristicSpec,
    ModelSpec,
    ProblemSpec,
    Registered,
    SolverSpec,
)

SpecT = TypeVar("SpecT", bound=ComponentSpec)


def suggest(name: str, known: list[str]) -> str | None:
    """Closest known name, if any is close enough to be a typo."""
    matches = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
    return matches[0] if matches else None


class Registry:
    """Every registered component, by kind and name."""

    def __init__(self) -> None:
        self._entries: dict[str, dict[str, Registered]] = {kind: {} for kind in SPEC_KINDS}

    def add(self, spec: ComponentSpec, *, plugin: str, distribution: str | None = None) -> None:
        """Add a spec; two plugins claiming one name is an error naming both."""
        table = self._entries[spec.kind]
        if spec.name in table:
            other = table[spec.name]
            raise PluginError(
                f"{spec.kind} {spec.name!r} is registered by both {other.plugin!r} and {plugin!r}"
            )
        table[spec.name] = Registered(spec, plugin, distribution)

    def entries(self, kind: str) -> list[Registered]:
        """Registered entries of one kind, sorted by name."""
        return [self._entries[kind][name] for name in sorted(self._entries[kind])]

    def names(self, kind: str, problem: str | None = None) -> list[str]:
        """Names of one kind (restricted to those applying to ``problem``)."""
        return [entry.spec.name for entry in self.entries(kind)
                if problem is None or entry.spec.applies(problem)]

    def lookup(self, kind: str, name: str, *, problem: str | None = None,
               check_available: bool = True) -> ComponentSpec:
        """The spec ``kind``/``name``, checked against ``problem`` and availability."""
        table = self._entries[kind]
        entry = table.get(name)
        if entry is None:
            known = self.names(kind, problem)
            raise UnknownComponentError(kind, name, known, suggestion=suggest(name, known))
        spec = entry.spec
        if problem is not None and not spec.applies(problem):
            known = self.names(kind, problem)
            raise UnknownComponentError(
                kind, f"{name}' does not apply to problem '{problem}", known,
                suggestion=None,
            )
        if check_available:
            missing = spec.missing_modules()
            if missing:
                raise MissingDependencyError(f"{kind} {name!r}", missing[0], spec.extra)
        return spec

    def registered(self, kind: str, name: str) -> Registered:
        """The registry entry (spec and plugin) for ``kind``/``name``."""
        self.lookup(kind, name, check_available=False)
        return self._entries[kind][name]

    # Typed access -----------------------------------------------------------------

    def _typed(self, kind: str, cls: type[SpecT], name: str, problem: str | None) -> SpecT:
        spec = self.lookup(kind, name, problem=problem)
        assert isinstance(spec, cls)
        return spec

    def problem(self, name: str) -> ProblemSpec:
        """The problem spec called ``name``."""
        return self._typed("problem", ProblemSpec, name, None)

    def solver(self, name: str, problem: str | None = None) -> SolverSpec:
        """The solver spec called ``name``."""
        return self._typed("solver", SolverSpec, name, problem)

    def bound(self, name: str, problem: str | None = None) -> BoundSpec:
        """The bound spec called ``name``."""
        return self._typed("bound", BoundSpec, name, problem)

    def heuristic(self, name: str, problem: str | None = None) -> HeuristicSpec:
        """The heuristic spec called ``name``."""
        return self._typed("heuristic", HeuristicSpec, name, problem)

    def backend(self, name: str, problem: str | None = None) -> BackendSpec:
        """The backend spec called ``name``."""
        return self._typed("backend", BackendSpec, name, problem)

    def model(self, name: str, problem: str | None = None) -> ModelSpec:
        """The model spec called ``name``."""
        return self._typed("model", ModelSpec, name, problem)

    def executor(self, name: str) -> ExecutorSpec:
        """The executor spec called ``name``."""
        return self._typed("executor", ExecutorSpec, name, None)

    def command(self, name: str) -> CommandSpec:
        """The command spec called ``name``."""
        return self._typed("command", CommandSpec, name, None)

    def benchmark(self, name: str) -> BenchmarkSpec:
        """The benchmark spec called ``name``."""
        return self._typed("benchmark", BenchmarkSpec, name, None)
