"""The R-TDC search honours its deadline inside one node, not only between nodes.

On a perroquet of hundreds of pairs one d-OR expansion schedules every controllable
once (thousands of propagations) and one leaf enumeration runs dozens of
Bellman-Ford passes; with the deadline polled only between nodes, ``--time-limit 1``
took 20 s at 1000 pairs.  A clock that runs out after a fixed number of polls makes
this deterministic: the search must stop at the first poll past it, with verdict
``unknown`` (never a negative verdict from a cut-short expansion).
"""

from __future__ import annotations

import functools

from maneuver.budget import Budget, Deadline
from maneuver.plugins.backends.temporal.dispatch import solve_dtn
from maneuver.problems.dtnu.scenarios.perroquet import perroquet
from maneuver.problems.dtnu.solvers.leaf import TIME_LIMIT, LeafProblem, solve_leaf
from maneuver.problems.dtnu.solvers.rtdc import solve_rtdc


class PollLimit(Deadline):
    """Expired from its ``polls``-th call of :meth:`expired` on (no wall clock)."""

    __slots__ = ("calls", "polls")

    def __init__(self, polls: int) -> None:
        super().__init__(Budget())
        self.polls = polls
        self.calls = 0

    def expired(self) -> bool:
        self.calls += 1
        return self.calls >= self.polls


LEAF_SOLVER = functools.partial(solve_dtn, method="auto")


def test_the_search_stops_inside_a_large_expansion_with_no_verdict() -> None:
    dtnu = perroquet(60, 10, 25, 65, 40, 40)
    deadline = PollLimit(40)
    outcome = solve_rtdc(dtnu, deadline, leaf_solver=LEAF_SOLVER, strong_check=False)
    assert outcome.status == "unknown"
    # stopped at the poll that saw the deadline, not after a whole expansion of
    # 120 controllables (each scheduling polled once)
    assert deadline.calls <= 45


def test_a_leaf_enumeration_past_the_deadline_is_undecided_not_false() -> None:
    # x1 - x0 in [5, 5] or [7, 7], x1 - x0 in [6, 6] or [8, 8]: infeasible, but
    # proving it takes four STN checks; the deadline passes after the first
    edges = (((1, 0, 5, 5), (1, 0, 7, 7)), ((1, 0, 6, 6), (1, 0, 8, 8)))
    problem = LeafProblem((0,), edges)
    answer = solve_leaf(problem, None, LEAF_SOLVER, PollLimit(1))
    assert answer.value is None and answer.method == TIME_LIMIT
    proven = solve_leaf(problem, None, LEAF_SOLVER, Budget().start())
    assert proven.value is False and proven.method == "enumeration"
