"""Exact types of temporal networks (thesis §2.6).

A *difference* ``x[later] - x[earlier] ∈ [lower, upper]`` is the free constraint of
a Simple Temporal Network; a Disjunctive Temporal Network (DTN) is a conjunction of
disjunctions of differences, the form of the leaves of the R-TDC tree search once
every uncontrollable timepoint has occurred (thesis §6.2.2.1).

Times are exact (:mod:`~maneuver.plugins.backends.temporal.time_values`): a finite
time is a :class:`fractions.Fraction`, an absent bound is the float ``math.inf`` or
``-math.inf``; bounds given otherwise are converted by its one rule,
:func:`~maneuver.plugins.backends.temporal.time_values.to_time`.  Variable 0 is the
reference timepoint "zero": an absolute time is a difference from it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

from maneuver.plugins.backends.temporal.time_values import Time, to_time


@dataclass(frozen=True)
class Difference:
    """``x[later] - x[earlier] ∈ [lower, upper]`` over variable indices (thesis §2.6).

    ``lower`` is a Fraction or ``-inf``, ``upper`` a Fraction or ``+inf``.  An empty
    interval (``lower > upper``) is allowed: such a difference is simply unsatisfiable
    (propagation in a tree search produces them).
    """

    later: int
    earlier: int
    lower: Time = -math.inf
    upper: Time = math.inf

    def __post_init__(self) -> None:
        for name in ("later", "earlier"):
            index = getattr(self, name)
            if isinstance(index, bool) or not isinstance(index, int) or index < 0:
                raise ValueError(f"{name} must be a variable index >= 0, got {index!r}")
        lower, upper = to_time(self.lower), to_time(self.upper)
        if lower == math.inf:
            raise ValueError("lower bound cannot be +inf")
        if upper == -math.inf:
            raise ValueError("upper bound cannot be -inf")
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)

    def holds(self, schedule: Sequence[Time]) -> bool:
        """Whether ``schedule`` satisfies this difference, exactly."""
        gap = schedule[self.later] - schedule[self.earlier]
        return self.lower <= gap <= self.upper

    @property
    def trivial(self) -> bool:
        """True when every schedule satisfies it (both bounds infinite, or a self-loop
        whose interval holds 0)."""
        if self.later == self.earlier:
            return self.lower <= 0 <= self.upper
        return self.lower == -math.inf and self.upper == math.inf

    @property
    def void(self) -> bool:
        """True when no schedule satisfies it (empty interval, or a self-loop whose
        interval excludes 0)."""
        if self.lower > self.upper:
            return True
        return self.later == self.earlier and not self.lower <= 0 <= self.upper


@dataclass(frozen=True)
class DTN:
    """A Disjunctive Temporal Network: every disjunction must hold (thesis §2.6).

    A disjunction of length 1 is a plain STN constraint; an empty disjunction is
    unsatisfiable.
    """

    n_variables: int
    disjunctions: tuple[tuple[Difference, ...], ...]

    def __post_init__(self) -> None:
        if isinstance(self.n_variables, bool) or not isinstance(self.n_variables, int) or (
            self.n_variables < 1
        ):
            raise ValueError(
                f"n_variables must be >= 1 (variable 0 is zero), got {self.n_variables!r}")
        disjunctions = tuple(tuple(group) for group in self.disjunctions)
        for position, group in enumerate(disjunctions):
            for difference in group:
                if not isinstance(difference, Difference):
                    raise TypeError(f"disjunction {position} holds {difference!r}, "
                                    "not a Difference")
                if max(difference.later, difference.earlier) >= self.n_variables:
                    raise ValueError(f"disjunction {position}: {difference} names a variable "
                                     f">= n_variables={self.n_variables}")
        object.__setattr__(self, "disjunctions", disjunctions)

    @classmethod
    def from_stn(cls, n_variables: int, differences: Iterable[Difference]) -> DTN:
        """A DTN whose disjunctions all have length 1."""
        return cls(n_variables, tuple((difference,) for difference in differences))

    def chosen_differences(self, chosen: Sequence[int]) -> list[Difference]:
        """The STN made of disjunct ``chosen[i]`` of each disjunction ``i``."""
        if len(chosen) != len(self.disjunctions):
            raise ValueError("one chosen disjunct per disjunction is needed")
        return [group[index] for group, index in zip(self.disjunctions, chosen, strict=True)]

    def satisfied_by(self, schedule: Sequence[Time]) -> bool:
        """Whether ``schedule`` satisfies every disjunction, exactly."""
        return all(any(d.holds(schedule) for d in group) for group in self.disjunctions)


@dataclass(frozen=True)
class DTNSolution:
    """What a DTN backend established.

    ``feasible`` is ``None`` when the budget ran out first.  When feasible,
    ``schedule`` is exact (``schedule[0] == 0``) and ``chosen[i]`` is the index of a
    disjunct of disjunction ``i`` that the schedule satisfies.
    """

    feasible: bool | None
    schedule: tuple[Fraction, ...] | None = None
    chosen: tuple[int, ...] | None = None
    stats: dict[str, Any] = field(default_factory=dict)
