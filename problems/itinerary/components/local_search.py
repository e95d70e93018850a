"""The heuristics of the local-search solver ``local`` (thesis §4.3, Figure 4.3).

A stack picks, as ``[[heuristics]]`` entries, where the search starts and what
improves the order:

- **start orders** (``propose(deadline)``): ``random_order``, ``nearest_neighbour``,
  ``gcn_order`` (the GCN's recursive order, §4.3.1); the cheapest of them starts the
  search;
- **improvers** (prepared objects that also have ``improve(order, deadline,
  on_improve)``): ``local_search`` (2-opt / or-opt with neighbour lists and iterated
  double-bridge kicks: :mod:`~maneuver.problems.itinerary.solvers.local_search`)
  and ``fast_tsp`` (the compiled local search of the ``fast-tsp`` library, extra
  ``fast``; symmetric matrices only).  Each improver in turn works on the best order
  so far; improvements are reported as incumbents as they come (``maneuver_incumbent``).

The solvers that run them (``local``, and ``auto`` for many mandatory nodes) are in
:mod:`~maneuver.problems.itinerary.components.local_solver` and
:mod:`~maneuver.problems.itinerary.components.automatic`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from maneuver.budget import Deadline
from maneuver.problems.itinerary.components.heuristics import share_of
from maneuver.problems.itinerary.paths.prepared import PreparedMission
from maneuver.problems.itinerary.paths.terminals import OrderSolution, order_cost
from maneuver.problems.itinerary.solvers.heuristics import nearest_neighbour_order
from maneuver.problems.itinerary.solvers.local_search import (
    LocalSearchSettings,
    iterated_local_search,
)
from maneuver.problems.itinerary.solvers.tour_matrices import (
    bounded_tour_matrix,
    cycle_to_path,
)

__all__ = [
    "FastTsp",
    "FastTspOptions",
    "IteratedLocalSearch",
    "IteratedLocalSearchOptions",
    "NearestNeighbour",
    "RandomOrder",
    "RandomOrderOptions",
]


def _solution(costs: np.ndarray, order: tuple[int, ...], source: str,
              stats: dict[str, Any] | None = None) -> OrderSolution:
    return OrderSolution(order, order_cost(costs, order), False, -math.inf,
                         {"source": source, **(stats or {})})


#: Part of the improver's time that fast-tsp gets; the exact-cost polish has the rest.
FAST_TSP_SHARE = 0.9


# -- start orders ----------------------------------------------------------------------

@dataclass(frozen=True)
class RandomOrderOptions:
    """``seed``: the shuffle's seed, combined with the mission's terminals so that two
    missions get different orders and the same mission the same one."""

    seed: int = 0


class RandomOrder:
    """``[[heuristics]] name = "random_order"``: a shuffled order (the thesis' 2-opt
    baseline starts there, Table 4.2)."""

    name = "random_order"

    def __init__(self, options: RandomOrderOptions | None = None) -> None:
        self.options = options or RandomOrderOptions()

    def prepare(self, prepared: PreparedMission) -> _FixedOrder:
        seeds = [self.options.seed, *(int(t) for t in prepared.terminals)]
        order = np.random.default_rng(seeds).permutation(np.arange(1, prepared.k + 1))
        return _FixedOrder(_solution(prepared.costs, tuple(int(t) for t in order),
                                     self.name))


class NearestNeighbour:
    """``[[heuristics]] name = "nearest_neighbour"``: the cheapest unvisited terminal
    next, from the start (no improvement: that is the improvers' job)."""

    name = "nearest_neighbour"

    def __init__(self, options: Any = None) -> None:
        self.options = options

    def prepare(self, prepared: PreparedMission) -> _FixedOrder:
        return _FixedOrder(_solution(prepared.costs, nearest_neighbour_order(prepared.costs),
                                     self.name))


class _FixedOrder:
    def __init__(self, solution: OrderSolution) -> None:
        self.solution = solution

    def propose(self, deadline: Deadline) -> OrderSolution | None:
        """The order computed in ``prepare``, even past the deadline: it is at hand, and
        a solve whose budget the shortest paths took answers ``feasible`` with it."""
        return self.solution


# -- improvers -------------------------------------------------------------------------

class _OrderImprover:
    """A heuristic that improves a given order (the ``local`` solver reads
    ``improves_orders``), holding its options."""

    improves_orders = True

    def __init__(self, options: Any) -> None:
        self.options = options


class _PreparedImprover:
    """An improver prepared on one mission: its owner and the terminal costs."""

    def __init__(self, owner: _OrderImprover, prepared: PreparedMission) -> None:
        self.owner = owner
        self.costs = prepared.costs


@dataclass(frozen=True)
class IteratedLocalSearchOptions:
    """The search of :func:`~maneuver.problems.itinerary.solvers.local_search.
    iterated_local_search`: ``neighbours`` candidate arcs per terminal; ``or_opt``
    (False: 2-opt moves only); ``kick_segment``, longest segment a double-bridge kick
    swaps; ``max_kicks`` (``0``: descent only, the thesis' converged 2-opt; unset:
    until the time share ends); ``patience``: stop after this many kicks in a row
    without a better order (unset: never); ``time_share`` of the remaining budget;
    ``seed``."""

    neighbours: int = 8
    or_opt: bool = True
    kick_segment: int = 30
    max_kicks: int | None = None
    time_share: float = 1.0
    seed: int = 0
    patience: int | None = None

    def __post_init__(self) -> None:
        self.settings()  # validates
        if not 0 < self.time_share <= 1:
            raise ValueError(f"time_share must be in (0, 1], got {self.time_share}")

    def settings(self) -> LocalSearchSettings:
        return LocalSearchSettings(self.neighbours, self.or_opt, self.kick_segment,
                                   self.max_kicks, self.seed, self.patience)


class IteratedLocalSearch(_OrderImprover):
    """``[[heuristics]] name = "local_search"``: improves an order by 2-opt, or-opt
    and double-bridge kicks (alone in a stack: from the nearest-neighbour order)."""

    name = "local_search"

    def __init__(self, options: IteratedLocalSearchOptions | None = None) -> None:
        super().__init__(options or IteratedLocalSearchOptions())

    def prepare(self, prepared: PreparedMission) -> _PreparedSearch:
        return _PreparedSearch(self, prepared)


class _PreparedSearch(_PreparedImprover):

    def improve(self, order: tuple[int, ...], deadline: Deadline,
                on_improve: Any = None) -> OrderSolution:
        options = self.owner.options
        outcome = iterated_local_search(self.costs, order, share_of(deadline, options.time_share),
                                        options.settings(), on_improve)
        return OrderSolution(outcome.order, outcome.cost, False, -math.inf,
                             {"source": self.owner.name, **outcome.stats})

    def propose(self, deadline: Deadline) -> OrderSolution | None:
        """Improved from the nearest-neighbour order; past the deadline that order
        itself (milliseconds), so that a solve out of time still has an answer."""
        start = nearest_neighbour_order(self.costs)
        if deadline.expired():
            return _solution(self.costs, start, self.owner.name)
        return self.improve(start, deadline)


@dataclass(frozen=True)
class FastTspOptions:
    """``time_share`` of the remaining budget given to ``fast_tsp.find_tour`` (it
    uses all of it); ``seconds`` when the solve has no time limit; ``threads``."""

    time_share: float = 1.0
    seconds: float = 2.0
    threads: int = 1

    def __post_init__(self) -> None:
        if not 0 < self.time_share <= 1:
            raise ValueError(f"time_share must be in (0, 1], got {self.time_share}")
        if not (math.isfinite(self.seconds) and self.seconds > 0):
            raise ValueError(f"seconds must be positive, got {self.seconds}")
        if isinstance(self.threads, bool) or not isinstance(self.threads, int) \
                or self.threads < 1:
            raise ValueError(f"threads must be a positive integer, got {self.threads!r}")


class FastTsp(_OrderImprover):
    """``[[heuristics]] name = "fast_tsp"`` (extra ``fast``): the compiled local search
    of the ``fast-tsp`` library on the symmetric closure, the start-to-destination
    path made a tour by a forced ``dest -> start`` edge.  fast-tsp takes 16-bit
    distances: the matrix is scaled into them, the tour re-priced in the true costs
    and polished by the exact-cost descent.  It builds its own start (the input
    order is kept when nothing better is found).
    An asymmetric matrix (a directed graph), or one whose cost ratio is too large for
    16 bits, is handed to ``local_search`` instead, which the stats say (``engine``,
    ``fallback_reason``)."""

    name = "fast_tsp"

    def __init__(self, options: FastTspOptions | None = None) -> None:
        import fast_tsp  # noqa: F401  (the spec's requires: fails at stack build time)

        super().__init__(options or FastTspOptions())

    def prepare(self, prepared: PreparedMission) -> _PreparedFastTsp:
        return _PreparedFastTsp(self, prepared)

    def tour_of_matrix(self, matrix: np.ndarray, seconds: float) -> list[int]:
        """fast-tsp's tour of a closed-tour matrix of 16-bit entries within ``seconds``,
        on this component's threads: the order search of a mission solved on
        candidate legs, which has no terminal matrix to ``prepare`` on
        (:mod:`~maneuver.problems.itinerary.components.large_missions`)."""
        import fast_tsp

        tour = fast_tsp.find_tour(matrix, seconds, max_threads=self.options.threads)
        return [int(t) for t in tour]


class _PreparedFastTsp(_PreparedImprover):

    def _fallback(self, order: tuple[int, ...], deadline: Deadline,
                  reason: str) -> OrderSolution:
        """The Python local search on the true costs, the stats saying why."""
        fallback = iterated_local_search(self.costs, order,
                                         share_of(deadline, self.owner.options.time_share))
        return OrderSolution(fallback.order, fallback.cost, False, -math.inf,
                             {"source": self.owner.name, "engine": "local_search",
                              "fallback_reason": reason, **fallback.stats})

    def improve(self, order: tuple[int, ...], deadline: Deadline,
                on_improve: Any = None) -> OrderSolution:
        """fast-tsp on the matrix scaled into its 16-bit range, its tour re-priced in
        the true costs and polished by the exact-cost 2-opt / or-opt descent (the
        scaling rounds costs, so its local optimum need not be ours)."""
        import fast_tsp

        options = self.owner.options
        start_cost = order_cost(self.costs, order)
        if len(order) < 3:
            return self._fallback(order, deadline, "fewer than 3 mandatory nodes")
        bounded = bounded_tour_matrix(self.costs)
        if bounded.matrix is None:
            return self._fallback(order, deadline, bounded.reason)
        remaining = deadline.remaining()
        seconds = options.seconds if remaining == math.inf else \
            max(0.01, remaining * options.time_share * FAST_TSP_SHARE)
        started = time.perf_counter()
        tour = fast_tsp.find_tour(bounded.matrix, seconds, max_threads=options.threads)
        elapsed = time.perf_counter() - started
        found = tuple(cycle_to_path(list(tour), self.costs.shape[0] - 1, self.costs)[1:-1])
        polished = iterated_local_search(self.costs, found, deadline,
                                         LocalSearchSettings(max_kicks=0))
        found, cost = polished.order, polished.cost
        if not cost < start_cost:
            found, cost = tuple(order), start_cost
        elif on_improve is not None:
            on_improve(cost)
        return OrderSolution(found, cost, False, -math.inf,
                             {"source": self.owner.name, "engine": "fast_tsp",
                              "scale": bounded.scale, "seconds": elapsed,
                              "polish_moves": polished.stats.get("moves", 0)})

    def propose(self, deadline: Deadline) -> OrderSolution | None:
        """Improved from the nearest-neighbour order; past the deadline that order
        itself (milliseconds), so that a solve out of time still has an answer."""
        start = nearest_neighbour_order(self.costs)
        if deadline.expired():
            return _solution(self.costs, start, self.owner.name)
        return self.improve(start, deadline)
