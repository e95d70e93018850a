"""Local search on the terminal matrix: 2-opt, or-opt and iterated kicks (thesis §4.3).

The thesis improves an order with 2-opt (Appendix B, Algorithm 8), re-pricing the
whole order after every candidate swap.  Here every move is priced in ``O(1)`` and
tried only along neighbour lists, with don't-look bits
(:mod:`maneuver.problems.itinerary.solvers.local_search_moves`: 2-opt, or-opt, the
double-bridge kick), and this module drives them:

- **descent**: first-improvement 2-opt (and or-opt) moves from the given order
  until none improves: a local optimum;
- **iterated local search**: once no move improves, a *segment-local double
  bridge* (swap two short adjacent segments: three arcs change, nothing is
  reversed, so it is valid on asymmetric costs) kicks the order, the descent
  repairs it from the kicked terminals only, and the result is kept when it is no
  worse; otherwise the best order is restored.  This repeats until the deadline.

The tour is the open path ``0 -> order -> k + 1`` with both ends fixed.  ``inf``
entries (a directed closure with pairs that cannot reach each other) are replaced by
a cost larger than any finite path, so an order through one is always worse than
any finite order.
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from maneuver.budget import Deadline
from maneuver.problems.itinerary.paths.terminals import order_cost
from maneuver.problems.itinerary.solvers.local_search_moves import (
    Descent,
    PathState,
    finite_costs,
    neighbour_lists,
)

__all__ = [
    "LocalSearchOutcome",
    "LocalSearchSettings",
    "PathState",
    "iterated_local_search",
    "neighbour_lists",
    "two_opt_descent",
]


@dataclass(frozen=True)
class LocalSearchSettings:
    """How the search runs.

    ``neighbours``: candidate arcs per terminal (neighbour lists); ``or_opt``: also
    try or-opt moves (plain 2-opt otherwise); ``kick_segment``: longest segment a
    double-bridge kick swaps; ``max_kicks``: stop after this many kicks (``None``:
    until the deadline; ``0``: descent only); ``seed``: the kicks' random choices;
    ``patience``: stop after this many kicks in a row that found nothing better
    (``None``: never; a solver that certifies the answer next stops wasting time).
    """

    neighbours: int = 10
    or_opt: bool = True
    kick_segment: int = 30
    max_kicks: int | None = None
    seed: int = 0
    patience: int | None = None

    def __post_init__(self) -> None:
        for name in ("neighbours", "kick_segment"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        for name in ("max_kicks", "patience"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                      or value < 0):
                raise ValueError(f"{name} must be a non-negative integer (or unset), "
                                 f"got {value!r}")


@dataclass
class LocalSearchOutcome:
    """The best order found, its cost on the original matrix, and counters."""

    order: tuple[int, ...]
    cost: float
    stats: dict[str, float | int] = field(default_factory=dict)


def _epsilon(costs: np.ndarray) -> float:
    finite = costs[np.isfinite(costs)]
    scale = float(np.abs(finite).max()) if finite.size else 1.0
    return 1e-9 * max(1.0, scale) * costs.shape[0]


def _prepared(costs: np.ndarray, settings: LocalSearchSettings
              ) -> tuple[np.ndarray, bool, list[list[int]], list[list[int]], float]:
    matrix = finite_costs(costs)
    symmetric = bool(np.array_equal(matrix, matrix.T))
    successors, predecessors = neighbour_lists(matrix, settings.neighbours)
    return matrix, symmetric, successors, predecessors, _epsilon(matrix)


def two_opt_descent(costs: np.ndarray, order: Sequence[int], deadline: Deadline | None = None,
                    settings: LocalSearchSettings | None = None) -> LocalSearchOutcome:
    """2-opt (and or-opt unless ``settings.or_opt`` is False) from ``order`` until no
    move improves: a local optimum, never worse than ``order``."""
    settings = settings or LocalSearchSettings(max_kicks=0)
    if settings.max_kicks != 0:
        settings = LocalSearchSettings(settings.neighbours, settings.or_opt,
                                       settings.kick_segment, 0, settings.seed,
                                       settings.patience)
    return iterated_local_search(costs, order, deadline, settings)


def iterated_local_search(costs: np.ndarray, order: Sequence[int],
                          deadline: Deadline | None = None,
                          settings: LocalSearchSettings | None = None,
                          on_improve: Callable[[float], None] | None = None
                          ) -> LocalSearchOutcome:
    """Descent from ``order``, then double-bridge kicks until the deadline (or
    ``settings.max_kicks``); the best order seen, never worse than ``order``.

    ``on_improve(cost)`` is called with each new best cost after the first descent
    (at most every 10 ms, and once more at the end if the last one was held back).
    Without a deadline, ``max_kicks = None`` means ``10 * k`` kicks.
    """
    settings = settings or LocalSearchSettings()
    started = time.perf_counter()
    costs = np.asarray(costs, dtype=np.float64)
    k = costs.shape[0] - 2
    start_order = tuple(int(t) for t in order)
    start_cost = order_cost(costs, start_order)
    stats: dict[str, float | int] = {"moves": 0, "kicks": 0, "accepted_kicks": 0,
                                     "improvements": 0}
    if k < 2:
        stats["seconds"] = time.perf_counter() - started
        return LocalSearchOutcome(start_order, start_cost, stats)
    matrix, symmetric, successors, predecessors, epsilon = _prepared(costs, settings)
    state = PathState(matrix, start_order, symmetric)
    descent = Descent(state, successors, predecessors, settings.or_opt, epsilon)
    descent.push(state.tour)
    descent.run(deadline)
    reports = _Reports(costs, on_improve)
    best_tour, kicks, accepted, improvements = _kick_and_repair(
        state, descent, settings, k, deadline, epsilon, reports)
    reports.flush(best_tour)
    best_order = tuple(best_tour[1:-1])
    cost = order_cost(costs, best_order)
    if not cost <= start_cost:  # float drift can only tie: never hand back worse
        best_order, cost = start_order, start_cost
    stats.update({"moves": descent.moves, "kicks": kicks, "accepted_kicks": accepted,
                  "improvements": improvements,
                  "seconds": time.perf_counter() - started})
    return LocalSearchOutcome(best_order, cost, stats)


class _Reports:
    """``on_improve`` with the cost of each new best tour, at most every 10 ms, and the
    one held back last on :meth:`flush`: the search runs until its deadline (thesis
    §4.3), so a caller shows its progress without paying for a call per improvement."""

    def __init__(self, costs: np.ndarray, on_improve: Callable[[float], None] | None) -> None:
        self.costs = costs
        self.on_improve = on_improve
        self.last = time.perf_counter()
        self.held_back = False

    def improved(self, tour: list[int]) -> None:
        """A new best ``tour`` (start and destination included) was found."""
        now = time.perf_counter()
        if self.on_improve is not None:
            if now - self.last >= 0.01:
                self.on_improve(order_cost(self.costs, tour[1:-1]))
                self.last, self.held_back = now, False
            else:
                self.held_back = True

    def flush(self, tour: list[int]) -> None:
        """The search ended on the best ``tour``: report it if it was held back."""
        if self.held_back and self.on_improve is not None:
            self.on_improve(order_cost(self.costs, tour[1:-1]))


def _kick_and_repair(state: PathState, descent: Descent, settings: LocalSearchSettings,
                     k: int, deadline: Deadline | None, epsilon: float,
                     reports: _Reports) -> tuple[list[int], int, int, int]:
    """The kicks of iterated local search from the descended ``state``: the best tour
    and the counts of kicks, accepted kicks and improvements (thesis §4.3)."""
    best_tour, best_cost = state.snapshot()
    kicks_allowed = settings.max_kicks
    if kicks_allowed is None and deadline is None:
        kicks_allowed = 10 * k
    rng = random.Random(settings.seed)
    kicks = accepted = improvements = fruitless = 0
    patience = settings.patience
    longest = min(settings.kick_segment, max(1, k // 3))
    while k >= 3 and (kicks_allowed is None or kicks < kicks_allowed):
        if deadline is not None and deadline.expired():
            break
        if patience is not None and fruitless >= patience:
            break
        kicks += 1
        fruitless += 1
        first_length, second_length = rng.randint(1, longest), rng.randint(1, longest)
        if first_length + second_length > k:
            continue
        first = rng.randint(1, k + 1 - first_length - second_length)
        middle = first + first_length
        changed = state.swap_segments(first, middle, middle + second_length)
        descent.push(changed)
        if not descent.run(deadline):
            state.restore(best_tour, best_cost)
            break
        if state.cost < best_cost - epsilon:
            improvements += 1
            fruitless = 0
            accepted += 1
            best_tour, best_cost = state.snapshot()
            reports.improved(best_tour)
        elif state.cost <= best_cost + epsilon:
            accepted += 1
            best_tour, best_cost = state.snapshot()
        else:
            state.restore(best_tour, best_cost)
    return best_tour, kicks, accepted, improvements
