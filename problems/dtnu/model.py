"""The DTNU model (thesis Definition 1, §2.6, §6.1).

A DTNU ``Γ = (A, U, C, L)``: controllable timepoints ``A``, uncontrollable
timepoints ``U``, free constraints ``C`` (each a disjunction of conjuncts) and
contingency links ``L`` (each ``(a, [x1, y1] ∨ ... ∨ [xk, yk], u)``: ``u`` occurs on
its own ``d`` after ``a`` is scheduled, ``d`` in one of the intervals).

A conjunct is ``v_j - v_i ∈ [x, y]`` (a *difference* conjunct) or ``v ∈ [x, y]``
(a *unary* conjunct, absolute time, ``i`` is ``None``).  Bounds are exact
:mod:`~maneuver.plugins.backends.temporal.time_values` times, ``-inf``/``+inf`` allowed.
Timepoints are named by strings; a DTNU keeps them in a fixed order
(``timepoints`` = controllables then uncontrollables) so that indices are stable.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

from maneuver.plugins.backends.temporal.time_values import Time


@dataclass(frozen=True)
class Conjunct:
    """``later - earlier ∈ [lower, upper]``, or ``later ∈ [lower, upper]`` when ``earlier``
    is ``None``."""

    later: str
    earlier: str | None
    lower: Time
    upper: Time

    @property
    def is_unary(self) -> bool:
        """True for an absolute-time conjunct ``v ∈ [x, y]``."""
        return self.earlier is None

    def timepoints(self) -> tuple[str, ...]:
        """The one or two timepoints the conjunct mentions."""
        return (self.later,) if self.earlier is None else (self.later, self.earlier)


@dataclass(frozen=True)
class Constraint:
    """A free constraint: the disjunction of its conjuncts (at least one)."""

    conjuncts: tuple[Conjunct, ...]
    label: str = ""

    def timepoints(self) -> frozenset[str]:
        """Every timepoint the constraint mentions."""
        return frozenset(v for c in self.conjuncts for v in c.timepoints())


@dataclass(frozen=True)
class ContingencyLink:
    """``(activator, intervals, uncontrollable)``: ``uncontrollable - activator`` lies in
    one of ``intervals``, ordered and disjoint-or-touching, ``0 <= x1 <= y1 <= x2 ...``."""

    activator: str
    intervals: tuple[tuple[Time, Time], ...]
    uncontrollable: str
    label: str = ""


@dataclass(frozen=True)
class DTNU:
    """A disjunctive temporal network with uncertainty.

    File readers and :func:`maneuver.problems.dtnu.instance_checks.build_dtnu` validate what
    they build (:func:`~maneuver.problems.dtnu.instance_checks.validate`); a ``DTNU(...)``
    built by hand is not checked until it is passed to ``validate``.
    """

    controllables: tuple[str, ...]
    uncontrollables: tuple[str, ...]
    constraints: tuple[Constraint, ...]
    links: tuple[ContingencyLink, ...]
    name: str = field(default="", compare=False)

    @cached_property
    def timepoints(self) -> tuple[str, ...]:
        """Controllables then uncontrollables: the fixed index order."""
        return self.controllables + self.uncontrollables

    @cached_property
    def index(self) -> dict[str, int]:
        """Timepoint name -> index in :attr:`timepoints`."""
        return {name: i for i, name in enumerate(self.timepoints)}

    @cached_property
    def link_of(self) -> dict[str, ContingencyLink]:
        """Uncontrollable timepoint -> its contingency link."""
        return {link.uncontrollable: link for link in self.links}

    @cached_property
    def links_activated_by(self) -> dict[str, tuple[ContingencyLink, ...]]:
        """Controllable timepoint -> the links it activates."""
        found: dict[str, list[ContingencyLink]] = {}
        for link in self.links:
            found.setdefault(link.activator, []).append(link)
        return {a: tuple(v) for a, v in found.items()}

    @property
    def is_dtn(self) -> bool:
        """No uncontrollable timepoint (Definition 1)."""
        return not self.uncontrollables
