"""Search effort pinned on fixed seeds: a weaker bound or a missing cut fails here
instead of only slowing a run.

Five Algorithm-1 missions (thesis §3.2.3.1) on a seeded 60-node terrain, |M| = 10.
The B&B and A* are deterministic: their node counts are exact.  The closure MILP's
counters depend on the LP solver's pivoting, so they get a tolerance.  Recorded with
the bounds and cuts as shipped; an intended change of a bound or of the separation
updates these numbers (and should lower them)."""

from __future__ import annotations

import pytest

from maneuver.budget import Deadline
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.paths.prepared import prepare
from maneuver.problems.itinerary.solvers.branch_and_bound import solve_branch_and_bound
from maneuver.problems.itinerary.solvers.heuristics import nearest_neighbour_two_opt
from maneuver.problems.itinerary.solvers.node_bounds import ZetaNodeBound
from maneuver.stack import load_stack

#: per mission: B&B nodes with zeta and no incumbent (bnb-plain), with zeta and the
#: 2-opt incumbent (bnb), A* states expanded, closure MILP LP solves and cuts.
RECORDED = [
    (1567, 1558, 303, 4, 4),
    (661, 653, 134, 3, 2),
    (1107, 546, 266, 2, 1),
    (5469, 5224, 860, 4, 8),
    (493, 468, 147, 4, 5),
]


@pytest.fixture(scope="module")
def missions():
    graph = generators.terrain_graph(60, seed=11)
    chosen = generators.algorithm1_instances(graph, 1, 10, seed=11, max_pairs=5)
    assert len(chosen) == len(RECORDED)
    return chosen


@pytest.mark.parametrize("number", range(len(RECORDED)))
def test_branch_and_bound_nodes_are_pinned(missions, number):
    costs = prepare(missions[number]).costs
    plain_nodes, seeded_nodes = RECORDED[number][:2]
    plain = solve_branch_and_bound(costs, Deadline(), bound=ZetaNodeBound(costs))
    seeded = solve_branch_and_bound(costs, Deadline(),
                                    incumbent=nearest_neighbour_two_opt(costs),
                                    bound=ZetaNodeBound(costs))
    assert plain.proven_optimal and seeded.proven_optimal
    assert plain.cost == pytest.approx(seeded.cost)
    assert (plain.stats["nodes"], seeded.stats["nodes"]) == (plain_nodes, seeded_nodes)


@pytest.mark.parametrize("number", range(len(RECORDED)))
def test_astar_states_are_pinned(pm, missions, number):
    result = load_stack("itinerary/astar", host=pm).solve(missions[number])
    assert result.status.value == "optimal"
    assert result.stats["states_expanded"] == RECORDED[number][2]


def test_closure_milp_effort_is_pinned(pm, missions):
    """LP solves and cuts, summed over the five missions, within 25% (a missing cut
    family shows as more LP rounds, a broken one as fewer cuts and MIP rounds)."""
    stack = load_stack("itinerary/closure_milp", host=pm)
    lp_solves = cuts = 0
    for mission in missions:
        result = stack.solve(mission)
        assert result.status.value == "optimal"
        lp_solves += result.stats["lp_solves"]
        cuts += result.stats["cuts"]
    expected_lp = sum(row[3] for row in RECORDED)
    expected_cuts = sum(row[4] for row in RECORDED)
    assert lp_solves == pytest.approx(expected_lp, rel=0.25)
    assert cuts == pytest.approx(expected_cuts, rel=0.25)
