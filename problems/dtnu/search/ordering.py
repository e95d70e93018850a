"""Order of the children of a d-OR node: a pluggable component (thesis §6.2.4).

At a d-OR node the search may schedule any unscheduled controllable now or wait
(§6.2.2.1).  A *child order* receives a :class:`DecisionView` of the node and
returns its actions in the order to explore them; the learned MPNN of §6.2.4 is
one such order.  The order never changes what is proved (every child is explored
unless a truth check cuts it), only how fast: it must return a permutation of
``view.actions``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from maneuver.problems.dtnu.model import Conjunct as NamedConjunct
from maneuver.problems.dtnu.search_state import UNARY, CompiledDtnu, DtnuState
from maneuver.problems.dtnu.time_values import Time


@dataclass(frozen=True)
class Action:
    """A d-OR choice: ``"schedule"`` a controllable now, or ``"wait"`` ``duration``."""

    kind: str
    timepoint: str | None = None
    duration: Time | None = None


@dataclass(frozen=True)
class ScheduleOption:
    """What scheduling one controllable now would do (computed by the search)."""

    action: Action
    controllable: int
    child: DtnuState
    satisfied: int  # constraints it satisfies
    killed: int     # conjuncts it makes false


@dataclass
class DecisionView:
    """A d-OR node as a child order sees it."""

    compiled: CompiledDtnu
    state: DtnuState
    actions: tuple[Action, ...]
    options: tuple[ScheduleOption, ...]
    wait: Action | None

    @property
    def time(self) -> Time:
        return self.compiled.to_time(self.state.time)

    def constraints(self) -> list[tuple[NamedConjunct, ...]]:
        """``C'`` with names and exact times (absolute, not relative to ``t``)."""
        names, to_time = self.compiled.names, self.compiled.to_time
        assert self.state.constraints is not None
        return [tuple(NamedConjunct(names[later], None if earlier == UNARY else names[earlier],
                                    to_time(lower), to_time(upper))
                      for later, earlier, lower, upper in sorted(constraint))
                for constraint in sorted(self.state.constraints, key=sorted)]


class ChildOrder(Protocol):
    """Returns ``view.actions`` in the order to explore them."""

    def __call__(self, view: DecisionView) -> Sequence[Action]: ...


class ProgressFirstOrder:
    """Default order: schedules that satisfy constraints and falsify nothing first
    (most satisfied first), then the wait, then neutral schedules, then schedules
    that falsify conjuncts (fewest first; a violated constraint last)."""

    def __call__(self, view: DecisionView) -> Sequence[Action]:
        ranked: list[tuple[tuple[int, int, int], Action]] = []
        for position, option in enumerate(view.options):
            if option.child.dead:
                rank = (4, option.killed, position)
            elif option.killed:
                rank = (3, option.killed - option.satisfied, position)
            elif option.satisfied:
                rank = (0, -option.satisfied, position)
            else:
                rank = (2, 0, position)
            ranked.append((rank, option.action))
        if view.wait is not None:
            ranked.append(((1, 0, 0), view.wait))
        ranked.sort(key=lambda item: item[0])
        return [action for _, action in ranked]


class CreationOrder:
    """The thesis' baseline: controllables in index order, then the wait."""

    def __call__(self, view: DecisionView) -> Sequence[Action]:
        return list(view.actions)
