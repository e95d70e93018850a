"""Work after the deadline, found by clocks that count polls instead of seconds.

Two overruns measured at ``--time-limit 1`` with |M| = 300 on a 1000-node terrain:
A*'s fallback walk (nearest neighbour + 2-opt, a tenth of a second) was made after
the search had spent the whole budget, and the cvxpy backend computed HiGHS' time
limit before importing cvxpy and building its problem (most of a second).  Each
test fails when the work comes back on the wrong side of the deadline; no test
measures time.
"""

from __future__ import annotations

import numpy as np
import pytest

from maneuver.budget import Budget, Deadline
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.paths.prepared import prepare
from maneuver.problems.itinerary.solvers import astar
from maneuver.problems.itinerary.solvers.bounds import FAST_MASK_BITS


class ExpiresAfter(Deadline):
    """Expired from the ``polls``-th call of :meth:`expired` on."""

    __slots__ = ("calls", "polls")

    def __init__(self, polls: int) -> None:
        super().__init__(Budget())
        self.polls, self.calls = polls, 0

    def expired(self) -> bool:
        self.calls += 1
        return self.calls >= self.polls


def _large_mission():
    graph = generators.terrain_graph(120, seed=3)
    k = FAST_MASK_BITS + 4
    rng = np.random.default_rng(1)
    chosen = rng.choice(np.arange(2, graph.n), size=k, replace=False)
    return Mission.create(graph, graph.node_ids[0], graph.node_ids[1],
                                     [graph.node_ids[int(i)] for i in chosen])


def test_the_astar_fallback_walk_is_made_before_the_deadline(monkeypatch) -> None:
    mission = _large_mission()
    prepared = prepare(mission)
    deadline = ExpiresAfter(3)
    made_when: list[bool] = []
    original = astar._fallback_walk

    def watched(*args, **kwargs):
        made_when.append(deadline.calls >= deadline.polls)  # expired already?
        return original(*args, **kwargs)

    monkeypatch.setattr(astar, "_fallback_walk", watched)
    graph = mission.routing_graph
    to_targets = prepared.paths.distances_to(prepared.terminals[1:], Budget().start())
    outcome = astar.astar_planning_domain(
        graph.out_indptr, graph.out_indices, graph.out_weights, None, mission.start_index,
        mission.dest_index, mission.required_indices, deadline, to_targets=to_targets,
        closure=prepared.costs)
    assert not outcome.proven_optimal and outcome.path
    assert made_when == [False]


def test_the_cvxpy_time_limit_is_what_remains_when_highs_starts(monkeypatch) -> None:
    pytest.importorskip("cvxpy", reason="the cvxpy extra is not installed")
    from maneuver.plugins.backends import cvxpy_backend

    class Shrinking(Deadline):
        """Each look at the clock finds a second less left (the import, the build)."""

        __slots__ = ("left",)

        def __init__(self) -> None:
            super().__init__(Budget())
            self.left = 100.0

        def remaining(self) -> float:
            self.left -= 1.0
            return self.left

        def expired(self) -> bool:
            return self.left <= 0

    handed: list[float] = []
    monkeypatch.setattr(cvxpy_backend, "_solve_problem",
                        lambda cp, problem, settings: handed.append(settings["time_limit"]))
    deadline = Shrinking()
    model = cvxpy_backend.CvxpyBackend().new_model()
    model.add_variables(2, cost=[1.0, 2.0], lower=[0.0, 0.0], upper=[1.0, 1.0],
                        integer=[True, False])
    monkeypatch.setattr(cvxpy_backend, "require", _counting_require(deadline))
    model.solve(deadline)
    # the limit is the remaining time read after cvxpy was imported
    assert handed == [deadline.left]


def _counting_require(deadline):
    import cvxpy

    def require():
        deadline.remaining()  # importing takes time: the clock moves
        return cvxpy

    return require
