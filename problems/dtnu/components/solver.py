"""The R-TDC tree search as a stack component (thesis §6.2), and the factories of
its d-OR child orders (the ``[child_order]`` of a DTNU stack).

The leaf backend is ``components.backend``: the solver's spec declares
``default_backend = "dtn_auto"``, so the stack builds that one when the stack file
names none, and ``backend_capabilities = ("dtn",)``, so it refuses a backend that
cannot solve DTN leaves.

Every strategy the search finds is replayed by the independent executor against
sampled and extreme realizations of the uncontrollable timepoints
(:mod:`maneuver.problems.dtnu.execution.strategy_validator`) before it is reported:
a strategy the validator rejects is never reported ``controllable``.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from typing import Any

from maneuver.budget import Budget, Deadline
from maneuver.errors import ConfigError
from maneuver.problems.dtnu.execution.strategy_validator import validate_strategy
from maneuver.problems.dtnu.model import DTNU
from maneuver.problems.dtnu.solvers.ordering import CreationOrder, ProgressFirstOrder
from maneuver.problems.dtnu.solvers.rtdc import solve_rtdc
from maneuver.problems.dtnu.status import DtnuStatus
from maneuver.problems.dtnu.strategies.text import render_strategy
from maneuver.protocols import SolveContextLike
from maneuver.result import Result
from maneuver.stack import SolverComponents

MAX_VALIDATION_SAMPLES = 10_000
"""The most ``validation_samples`` (and ``minimum_realizations``) a stack may ask for."""

MAX_VALIDATION_GRACE = 3600.0
"""The longest ``validation_grace``, in seconds."""


@dataclass(frozen=True)
class TreeSearchOptions:
    """``memoize``: keep the transposition table of settled sub-DTNUs; ``strong_check``:
    first check strong controllability exactly (one fixed schedule for every
    realization) and answer with that schedule when it exists; ``widen``: when no
    strategy of the wait rules exists, search again with waits of one time unit;
    ``coverage_check``: close as false every node where a constraint fails the
    coverage test (no strategy at all satisfies it for every occurrence of its
    uncontrollables, :mod:`~maneuver.problems.dtnu.solvers.coverage`);
    ``rule_search_share``: with a time limit, the share of it the search of the wait
    rules gets before the unit-wait search takes the rest (1: the whole limit, no
    unit-wait search but the widening); ``validation_samples``:
    random realizations the validator replays on top of the extreme and boundary ones.

    With a time limit, validation gets what is left of the budget but at least
    ``validation_grace`` seconds and ``minimum_realizations`` replays (the report says
    whether it stopped early); without one it runs in full.

    Limits: ``validation_samples`` at most :data:`MAX_VALIDATION_SAMPLES` (10,000: a
    replay of a small DTNU that repeats a realization already seen costs about 40 µs
    and does not count towards ``minimum_realizations``, so more samples could
    outlast a time limit), ``minimum_realizations`` at most
    :data:`MAX_VALIDATION_SAMPLES` too, ``validation_grace`` finite, in ``(0, 3600]``
    seconds; ``rule_search_share`` in ``(0, 1]``."""

    memoize: bool = True
    strong_check: bool = True
    widen: bool = True
    coverage_check: bool = True
    rule_search_share: float = 0.5
    validation_samples: int = 200
    minimum_realizations: int = 64
    validation_grace: float = 0.25

    def __post_init__(self) -> None:
        for name in ("validation_samples", "minimum_realizations"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool):
                raise ValueError(f"{name} must be an integer, got {value!r}")
        if not 0 <= self.validation_samples <= MAX_VALIDATION_SAMPLES:
            raise ValueError(f"validation_samples must be in 0..{MAX_VALIDATION_SAMPLES}, "
                             f"got {self.validation_samples}")
        if not 1 <= self.minimum_realizations <= MAX_VALIDATION_SAMPLES:
            raise ValueError(f"minimum_realizations must be in 1..{MAX_VALIDATION_SAMPLES}, "
                             f"got {self.minimum_realizations}")
        share = self.rule_search_share
        if isinstance(share, bool) or not isinstance(share, int | float) \
                or not (math.isfinite(share) and 0 < share <= 1):
            raise ValueError(f"rule_search_share must be a number in (0, 1], got {share!r}")
        grace = self.validation_grace
        if isinstance(grace, bool) or not isinstance(grace, int | float) \
                or not (math.isfinite(grace) and 0 < grace <= MAX_VALIDATION_GRACE):
            raise ValueError(f"validation_grace must be a finite number of seconds in "
                             f"(0, {MAX_VALIDATION_GRACE:g}], got {grace!r}")


def _child_order(components: SolverComponents) -> Any:
    """The stack's ``[child_order]``; a child order under ``[[heuristics]]`` (stack
    files of the previous release) is taken with a warning, until maneuver 0.3."""
    legacy = list(components.heuristics)
    if not legacy:
        return components.child_order
    names = ", ".join(getattr(h, "name", type(h).__name__) for h in legacy)
    if components.child_order is not None or len(legacy) > 1:
        raise ConfigError(f"the R-TDC search takes one child order, under [child_order] "
                          f"(got [[heuristics]] {names})", field="heuristics")
    warnings.warn("a DTNU child order under [[heuristics]] is deprecated and goes away in "
                  "maneuver 0.3: name it in a [child_order] table instead",
                  DeprecationWarning, stacklevel=2)
    return legacy[0]


class TreeSearchSolver:
    """Search, validate, report.

    ``components.backend`` solves the DTN leaves (``solve(dtn, deadline)``, the
    ``dtn`` capability); ``components.child_order`` orders the d-OR children (a
    :class:`~maneuver.problems.dtnu.solvers.ordering.ChildOrder`; none: progress first)."""

    def __init__(self, config: TreeSearchOptions, components: SolverComponents) -> None:
        if components.backend is None:
            raise ConfigError("the R-TDC search needs a backend with the 'dtn' capability "
                              "(a stack builds the spec's default_backend, dtn_auto, when "
                              "its file names none)", field="backend.name")
        self.config = config
        self.components = components
        self.backend = components.backend
        self.child_order = _child_order(components)

    def solve(self, dtnu: DTNU, context: SolveContextLike) -> Result:
        if not isinstance(dtnu, DTNU):
            raise TypeError(f"the R-TDC search takes a DTNU, not {type(dtnu).__name__}")
        outcome = solve_rtdc(dtnu, context.deadline, leaf_solver=self.backend.solve,
                             child_order=self.child_order, memoize=self.config.memoize,
                             strong_check=self.config.strong_check,
                             widen=self.config.widen,
                             coverage_check=self.config.coverage_check,
                             rule_search_share=float(self.config.rule_search_share))
        stats = dict(outcome.stats)
        stats["leaf_backend"] = self.backend.name
        status = DtnuStatus(outcome.status)
        solution: dict[str, Any] | None = None
        message = None
        if outcome.strategy is not None:
            started = time.perf_counter()
            report = validate_strategy(dtnu, outcome.strategy,
                                       samples=self.config.validation_samples,
                                       deadline=self._validation_deadline(context.deadline),
                                       minimum=self.config.minimum_realizations)
            stats["validation_seconds"] = time.perf_counter() - started
            stats["validated_realizations"] = report.checked
            stats["validation_exhaustive"] = report.exhaustive
            stats["validation_stopped_by_deadline"] = report.stopped_by_deadline
            stats["validation_executor_replays"] = report.executor_replays
            if report.failures:
                durations, violations = report.failures[0]
                status = DtnuStatus.UNKNOWN
                message = (f"strategy rejected by the validator ({len(report.failures)} "
                           f"failing realizations, first {durations}: {violations[0]})")
            else:
                solution = {"strategy": outcome.strategy.to_json_dag(),
                            "text": render_strategy(outcome.strategy, dtnu)}
        return Result(status=status, solution=solution, stats=stats, message=message,
                      objective=None, bound=None)

    def _validation_deadline(self, deadline: Deadline) -> Deadline | None:
        """What is left of the solve's budget, and never less than ``validation_grace``
        seconds; no deadline (a full validation) when the solve has no time limit."""
        if deadline.budget.time_limit is None:
            return None
        seconds = max(deadline.remaining(), self.config.validation_grace)
        return Budget(time_limit=seconds).start()


def progress_first(options: Any) -> ProgressFirstOrder:
    """Factory of the default d-OR child order."""
    return ProgressFirstOrder()


def creation_order(options: Any) -> CreationOrder:
    """Factory of the thesis' baseline child order."""
    return CreationOrder()
