"""Typed registries of component specs, with lookups that fail loudly and helpfully.

Unknown name -> "did you mean ...? known: ..."; missing optional module -> the pip
extra to install.  Never ``None``, never a silent fallback.
"""

from __future__ import annotations

import difflib
from typing import TypeVar

from maneuver.errors import MissingDependencyError, PluginError, UnknownComponentError
from maneuver.specs import SPEC_KINDS, ComponentSpec, Registered

SpecT = TypeVar("SpecT", bound=ComponentSpec)


def suggest(name: str, known: list[str]) -> str | None:
    """Closest known name, if any is close enough to be a typo.

    Case is ignored (``itinerary/BNB`` suggests ``itinerary/bnb``): a name that
    differs only in case is the best match, then the closest in lower case.
    """
    by_lower: dict[str, str] = {}
    for known_name in known:
        by_lower.setdefault(known_name.lower(), known_name)
    lowered = name.lower()
    if lowered in by_lower:
        return by_lower[lowered]
    matches = difflib.get_close_matches(lowered, list(by_lower), n=1, cutoff=0.6)
    return by_lower[matches[0]] if matches else None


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

    def get(self, spec_class: type[SpecT], name: str, problem: str | None = None) -> SpecT:
        """The spec of kind ``spec_class.kind`` called ``name`` (typed), checked like
        :meth:`lookup`: ``registry.get(BoundSpec, "zeta", problem="itinerary")``."""
        spec = self.lookup(spec_class.kind, name, problem=problem)
        if not isinstance(spec, spec_class):
            raise PluginError(f"{spec_class.kind} {name!r} was registered as a "
                              f"{type(spec).__name__}, not a {spec_class.__name__}")
        return spec
