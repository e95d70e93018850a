"""Budgets and deadlines shared by every solver.

A :class:`Budget` is what the user asks for (seconds, search nodes); a
:class:`Deadline` is the running clock a solver polls in its loops.  A solver that
runs out returns its incumbent with status ``feasible`` (or ``unknown`` when it has
none): it never raises and never hangs.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from maneuver.errors import BudgetError

#: What a valid time limit is, in the words every entry point refuses a bad one with.
TIME_LIMIT_RULE = "must be a positive, finite number of seconds"


def is_time_limit(value: object) -> bool:
    """A number of seconds a clock can count down: a real number (a boolean is no
    number of seconds), positive, and finite as a float (``nan``, ``inf`` and an
    integer too large for a float are no deadline)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        seconds = float(value)
    except OverflowError:
        return False
    return math.isfinite(seconds) and seconds > 0


def check_time_limit(value: object, *, source: str | None = "Budget",
                     field: str | None = "time_limit", shown: object = None) -> None:
    """Refuse ``value`` unless it is a valid time limit (``None``: no limit).

    This is the one place that decides it: :class:`Budget`, a stack file's
    ``[budget] time_limit``, the CLI's ``--time-limit`` and the benchmarks' options
    all call it, so each refuses the same values in the same words.  The error names
    where the value came from (``source``, ``field``) and shows it as the user wrote
    it (``shown``, by default ``value`` itself: the CLI shows the text typed).
    """
    if value is None or is_time_limit(value):
        return
    raise BudgetError(TIME_LIMIT_RULE, source=source, field=field,
                      value=value if shown is None else shown)


@dataclass(frozen=True)
class Budget:
    """Resources granted to one solve.  ``None`` means unlimited."""

    time_limit: float | None = None
    node_limit: int | None = None

    def __post_init__(self) -> None:
        check_time_limit(self.time_limit)
        nodes = self.node_limit
        if nodes is not None and (
            isinstance(nodes, bool) or not isinstance(nodes, int) or nodes <= 0
        ):
            raise BudgetError("must be a positive integer", source="Budget",
                              field="node_limit", value=nodes)

    def start(self) -> Deadline:
        """Start the clock for this budget."""
        return Deadline(self)

    def merged(self, other: Budget | None) -> Budget:
        """Fields set in ``other`` override this budget's."""
        if other is None:
            return self
        if not isinstance(other, Budget):
            from maneuver.errors import ApiUsageError

            raise ApiUsageError("expected a maneuver.Budget (e.g. Budget(time_limit=5)) or None",
                                field="budget", value=other)
        return Budget(
            time_limit=other.time_limit if other.time_limit is not None else self.time_limit,
            node_limit=other.node_limit if other.node_limit is not None else self.node_limit,
        )


class Deadline:
    """A started budget: cheap to poll from a hot loop."""

    __slots__ = ("_end", "budget", "started")

    def __init__(self, budget: Budget | None = None) -> None:
        self.budget = budget or Budget()
        self.started = time.perf_counter()
        limit = self.budget.time_limit
        self._end = self.started + limit if limit is not None else math.inf

    def expired(self) -> bool:
        """True once the time limit has passed."""
        return time.perf_counter() >= self._end

    def remaining(self) -> float:
        """Seconds left (``inf`` without a time limit, never negative)."""
        return max(0.0, self._end - time.perf_counter())

    def elapsed(self) -> float:
        """Seconds since the clock started."""
        return time.perf_counter() - self.started

    def nodes_exhausted(self, nodes: int) -> bool:
        """True when ``nodes`` reaches the node limit."""
        limit = self.budget.node_limit
        return limit is not None and nodes >= limit
