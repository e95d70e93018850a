"""A lexicographic answer is ``optimal`` only when every stage proved its part.

The budget is made to run out at a chosen stage without any clock: the MILP backend is
wrapped so that every model from the ``k``-th on stops as by a time limit, with no walk
or with the first walk HiGHS finds (an incumbent, possibly poor).  Every answer marked
``optimal`` is then checked against an independent exact Pareto search (label setting
over (node, mandatory nodes visited) states, written here from the terrain alone).
"""

from __future__ import annotations

import heapq
import math
from typing import Any

import numpy as np
import pytest

from maneuver.budget import Budget
from maneuver.plugins.backends.milp import MilpSolution, MilpStatus
from maneuver.problems.multicriteria.model import MulticriteriaMission
from maneuver.problems.multicriteria.simulator import crossing_probability
from maneuver.problems.multicriteria.terrain import generate_terrain, terrain_from_node_link
from maneuver.problems.multicriteria.weather import Weather

STORM = Weather(8, 7, 8)


class _TimedOutModel:
    """A model whose solve stops as by a time limit, holding: no walk (``none``), the
    first walk HiGHS finds (``first``), or the worst walk the stage admits (``worst``:
    its objective negated), as a poor incumbent may be when the clock stops."""

    def __init__(self, model: Any, keep: str) -> None:
        self._model, self._keep = model, keep

    def __getattr__(self, name: str) -> Any:
        return getattr(self._model, name)

    def add_variables(self, count: int, *, cost: Any = 0.0, **options: Any) -> Any:
        if self._keep == "worst":
            cost = -np.asarray(cost, dtype=np.float64)
        return self._model.add_variables(count, cost=cost, **options)

    def solve(self, deadline: Any = None, relax: bool = False, **options: Any
              ) -> MilpSolution:
        if self._keep == "none":
            return MilpSolution(MilpStatus.TIME_LIMIT, math.nan, -math.inf, None, 0.0)
        if self._keep == "first":
            options = {**options, "gap": 1.0}
        solved = self._model.solve(deadline, relax, **options)
        return MilpSolution(MilpStatus.TIME_LIMIT, solved.objective, -math.inf,
                            solved.values, solved.seconds)


class _StagedBackend:
    """The stack's backend, its models from the ``proven``-th on stopped early."""

    def __init__(self, inner: Any, proven: int, keep: str) -> None:
        self._inner, self._proven, self._keep = inner, proven, keep
        self.built = 0
        self.name, self.capabilities = inner.name, inner.capabilities

    def new_model(self) -> Any:
        model = self._inner.new_model()
        self.built += 1
        return model if self.built <= self._proven else _TimedOutModel(model, self._keep)


def _mission(seed: int) -> MulticriteriaMission:
    terrain = generate_terrain(8, seed, side=2000)
    ids = terrain.graph.node_ids
    return MulticriteriaMission.create(terrain, STORM, ids[0], ids[1], [ids[3], ids[5]])


def _grid_mission(seed: int) -> MulticriteriaMission:
    """A 3 x 3 grid of 100 m edges, corner to corner through the centre: four walks
    share the least distance, with different expected interventions."""
    links = []
    for i in range(9):
        if i % 3 < 2:
            links.append({"source": i, "target": i + 1, "weight": 100,
                          "max_slope": 12 + (7 * i) % 10})
        if i < 6:
            links.append({"source": i, "target": i + 3, "weight": 100,
                          "max_slope": 12 + (3 * i) % 10})
    terrain = terrain_from_node_link({"nodes": [{"id": i} for i in range(9)],
                                      "links": links}, seed)
    return MulticriteriaMission.create(terrain, STORM, 0, 8, [4])


def _pareto_labels(instance: MulticriteriaMission) -> list[tuple[float, float]]:
    """The exact front of (distance, expected interventions) over every walk start ->
    dest through the mandatory nodes: label setting (both criteria non-negative, so a
    label popped in lexicographic order that no settled label dominates is final)."""
    terrain, mission = instance.terrain, instance.mission
    graph = terrain.graph
    p = crossing_probability(terrain, instance.weather)
    adjacency: dict[Any, list[tuple[Any, float, float]]] = {v: [] for v in graph.node_ids}
    for k, (t, h) in enumerate(zip(graph.edge_tails, graph.edge_heads, strict=True)):
        u, v = graph.node_ids[t], graph.node_ids[h]
        adjacency[u].append((v, float(graph.edge_weights[k]), 1.0 - float(p[k])))
        adjacency[v].append((u, float(graph.edge_weights[k]), 1.0 - float(p[k])))
    required = frozenset(mission.mandatory)
    settled: dict[tuple[Any, frozenset], list[tuple[float, float]]] = {}
    start = (mission.start, frozenset({mission.start}) & required)
    queue = [(0.0, 0.0, 0, start)]
    counter = 0
    while queue:
        d, q, _, state = heapq.heappop(queue)
        labels = settled.setdefault(state, [])
        if any(ld <= d + 1e-9 and lq <= q + 1e-12 for ld, lq in labels):
            continue
        labels.append((d, q))
        node, seen = state
        for nxt, dd, dq in adjacency[node]:
            counter += 1
            heapq.heappush(queue, (d + dd, q + dq, counter,
                                   (nxt, seen | (frozenset({nxt}) & required))))
    return settled.get((mission.dest, required), [])


def _dominated(point: tuple[float, float], front: list[tuple[float, float]]) -> bool:
    d, q = point
    return any(fd <= d + 1e-6 and fq <= q + 1e-9 and (fd < d - 1e-6 or fq < q - 1e-9)
               for fd, fq in front)


def _solve(mc_stack: Any, instance: MulticriteriaMission, proven: int, keep: str,
           slack: float) -> Any:
    stack = mc_stack("pcmco", probabilities="simulator", probing=False,
                     distance_slack=slack)
    stack.solver.backend = _StagedBackend(stack.solver.backend, proven, keep)
    return stack.solve(instance, Budget(time_limit=60))


@pytest.mark.parametrize(("proven", "stage"), [
    (0, "distance"), (1, "interventions"), (2, "distance_at_interventions")])
@pytest.mark.parametrize("keep", ["none", "first", "worst"])
def test_a_stage_that_runs_out_leaves_the_answer_feasible_naming_it(
        mc_host, mc_stack, proven, stage, keep):
    result = _solve(mc_stack, _mission(0), proven, keep, slack=0.3)
    if result.status == "unknown":  # the distance stage stopped with no walk at all
        assert proven == 0 and keep == "none"
        return
    assert result.status == "feasible"
    assert result.stats["unproven_stage"] == stage
    assert result.bound is None


def test_a_poor_second_stage_incumbent_does_not_make_the_shortest_walk_optimal(
        mc_host, mc_stack):
    """The shortest walk of the first stage is kept when the second stage's incumbent
    is worse, but that stage proved nothing: the walk may be dominated by another walk
    of the same distance, as here."""
    instance = _grid_mission(0)
    front = _pareto_labels(instance)
    result = _solve(mc_stack, instance, proven=1, keep="worst", slack=0.0)
    point = (result.objectives["distance"], result.objectives["expected_interventions"])
    assert _dominated(point, front)
    assert result.status == "feasible"
    assert result.stats["unproven_stage"] == "interventions"


def test_every_stage_proven_is_optimal_with_no_unproven_stage(mc_host, mc_stack):
    result = _solve(mc_stack, _mission(0), proven=3, keep="first", slack=0.3)
    assert result.status == "optimal"
    assert "unproven_stage" not in result.stats


@pytest.mark.parametrize("instance", [_mission(0), _mission(3), _grid_mission(0),
                                      _grid_mission(3)],
                         ids=["terrain-0", "terrain-3", "grid-0", "grid-3"])
def test_an_answer_marked_optimal_is_never_dominated(mc_host, mc_stack, instance):
    front = _pareto_labels(instance)
    assert front
    optimal = 0
    for slack in (0.0, 0.3):
        for proven in range(4):
            for keep in ("none", "first", "worst"):
                result = _solve(mc_stack, instance, proven, keep, slack)
                if result.status != "optimal":
                    continue
                optimal += 1
                point = (result.objectives["distance"],
                         result.objectives["expected_interventions"])
                assert not _dominated(point, front), (slack, proven, keep, point)
    assert optimal >= 2  # at least the fully proven runs of both slacks
