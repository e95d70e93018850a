"""Order of the children of a d-OR node: a pluggable component (thesis §6.2.4).

At a d-OR node the search may schedule any unscheduled controllable now or wait
(§6.2.2.1).  A child order has two steps, as bounds and heuristics do
(:mod:`maneuver.protocols`): a :class:`ChildOrder` component is *prepared* once
per solve on the compiled DTNU (:meth:`ChildOrder.prepare`: where the learned
MPNN of §6.2.4 will encode the instance once and cache what every node reads),
giving a :class:`NodeOrder`; the search calls that on a :class:`DecisionView` of
each d-OR node, and it returns the node's actions in the order to explore them.
The order never changes what is proved (every child is explored unless a truth
check cuts it), only how fast: it must return a permutation of ``view.actions``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from maneuver.plugins.backends.temporal.time_values import Time
from maneuver.problems.dtnu.model import Conjunct as NamedConjunct
from maneuver.problems.dtnu.solvers.state import UNARY, CompiledDtnu, DtnuState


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


@runtime_checkable
class NodeOrder(Protocol):
    """A child order prepared for one DTNU: ``view.actions`` in the order to explore."""

    def __call__(self, view: DecisionView) -> Sequence[Action]: ...


@runtime_checkable
class ChildOrder(Protocol):
    """A child-order component (``[child_order]`` of a DTNU stack).

    ``prepare(compiled)`` is called once per solve, before the tree search (the
    widened search of :func:`~maneuver.problems.dtnu.solvers.rtdc.solve_rtdc` reuses
    what it returns); ``compiled.dtnu`` is the instance as read."""

    def prepare(self, compiled: CompiledDtnu) -> NodeOrder: ...


def order_progress_first(view: DecisionView) -> Sequence[Action]:
    """Schedules that satisfy constraints and falsify nothing first (most satisfied
    first), then the wait, then neutral schedules, then schedules that falsify
    conjuncts (fewest first; a violated constraint last)."""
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


def order_by_creation(view: DecisionView) -> Sequence[Action]:
    """Controllables in index order, then the wait (the order the search creates)."""
    return list(view.actions)


class ProgressFirstOrder:
    """The default child order, :func:`order_progress_first` (it reads only the node,
    so preparing it computes nothing)."""

    def prepare(self, compiled: CompiledDtnu) -> NodeOrder:
        return order_progress_first


class CreationOrder:
    """The thesis' baseline child order, :func:`order_by_creation`."""

    def prepare(self, compiled: CompiledDtnu) -> NodeOrder:
        return order_by_creation
