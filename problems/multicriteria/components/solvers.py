"""The multi-criteria solvers as stack components: ``pco``, ``pcmco`` and ``pareto``
(thesis §5.2.3; the algorithms are in :mod:`.planning`).

Each builds the itinerary's flow model on the stack's MILP backend
(``components.backend``, capability ``milp``).  The crossing probabilities come from
the stack's ``[model]`` (the feasibility MLP of §5.2.2: ``probabilities = "model"``,
the default of ``pcmco`` and ``pareto``) or from the simulator's true probability
(``probabilities = "simulator"``: for tests and as a reference; it reads the terrain's
hidden traits, which a real planner cannot).  A stack that asks for the model without
naming one is refused when it is built, saying how to train a checkpoint; one that
names a ``[model]`` its solver does not use (``probabilities = "simulator"``) is
refused too, rather than loading a checkpoint for nothing.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from maneuver.errors import ConfigError
from maneuver.plugins.backends.milp import MilpBackend
from maneuver.problems.multicriteria.criteria import (
    check_model,
    model_probabilities,
    simulator_probabilities,
)
from maneuver.problems.multicriteria.model import MulticriteriaMission
from maneuver.problems.multicriteria.solvers.enumeration import enumerated_front
from maneuver.problems.multicriteria.solvers.planning import (
    DEFAULT_STEP,
    FlowPlanner,
    PlanPoint,
    knee_index,
)
from maneuver.problems.multicriteria.solvers.probe import preference_walk
from maneuver.protocols import SolveContextLike
from maneuver.result import ParetoPoint, Result
from maneuver.stack import SolverComponents

Provider = Literal["model", "simulator"]
TRAIN_HINT = ("train one with 'maneuver train feasibility --out feasibility.pt' and "
              "name it in [model] (name = \"feasibility_mlp\", checkpoint = "
              "\"feasibility.pt\"), or set probabilities = \"simulator\" in [solver]")


def _check_provider(value: str) -> None:
    if value not in ("model", "simulator"):
        raise ValueError(f"probabilities must be 'model' or 'simulator', got {value!r}")


@dataclass(frozen=True)
class PcoOptions:
    """``probabilities``: what the reported expected interventions are computed with
    (PCO itself plans on the distance only): ``simulator`` (default: needs no model)
    or ``model`` (the stack's ``[model]``, as for ``pcmco``: PCO's walk judged by the
    predictions the other planners trade against)."""

    probabilities: Provider = "simulator"

    def __post_init__(self) -> None:
        _check_provider(self.probabilities)


@dataclass(frozen=True)
class PcmcoOptions:
    """``probabilities``: ``model`` (the stack's ``[model]``, §5.2.2) or ``simulator``;
    ``probing``: start the distance stage from the Dijkstra walk on predicted
    preferences as incumbent and cutoff (the thesis' probed start; the same optimum);
    ``distance_slack``: the second stage may spend up to ``(1 + slack)`` times the
    shortest distance (0: strictly lexicographic; planning.py)."""

    probabilities: Provider = "model"
    probing: bool = True
    distance_slack: float = 0.0

    def __post_init__(self) -> None:
        _check_provider(self.probabilities)
        if not (isinstance(self.distance_slack, int | float)
                and 0.0 <= self.distance_slack <= 10.0):
            raise ValueError(f"distance_slack must be within 0..10, got "
                             f"{self.distance_slack!r}")


@dataclass(frozen=True)
class ParetoOptions:
    """``method``: ``epsilon`` (the whole front, ε-constraint), ``weighted_sum`` (the
    supported points only, ``weights`` values of λ) or ``enumerate`` (every walk of at
    most ``max_steps`` edges: tiny instances, tests); ``step``: the ε decrement of the
    expected interventions; ``choose``: the point reported as the solution: ``knee``
    (planning.py's rule), ``distance`` (the shortest) or ``interventions`` (the
    safest)."""

    probabilities: Provider = "model"
    method: Literal["epsilon", "weighted_sum", "enumerate"] = "epsilon"
    choose: Literal["knee", "distance", "interventions"] = "knee"
    step: float = DEFAULT_STEP
    weights: int = 11
    max_steps: int = 10
    probing: bool = True

    def __post_init__(self) -> None:
        _check_provider(self.probabilities)
        if self.method not in ("epsilon", "weighted_sum", "enumerate"):
            raise ValueError(f"method must be 'epsilon', 'weighted_sum' or 'enumerate', "
                             f"got {self.method!r}")
        if self.choose not in ("knee", "distance", "interventions"):
            raise ValueError(f"choose must be 'knee', 'distance' or 'interventions', "
                             f"got {self.choose!r}")
        if not (isinstance(self.step, int | float) and math.isfinite(self.step)
                and self.step > 0):
            raise ValueError(f"step must be a positive number, got {self.step!r}")
        if not 2 <= self.weights <= 1000:
            raise ValueError(f"weights must be within 2..1000, got {self.weights}")
        if not 1 <= self.max_steps <= 40:
            raise ValueError(f"max_steps must be within 1..40, got {self.max_steps}")


class MulticriteriaSolver:
    """Shared path: the probabilities, the planner, the Result."""

    name = "multicriteria"

    def __init__(self, config: Any, components: SolverComponents) -> None:
        self.config = config
        if components.backend is None:
            raise ConfigError(f"{type(self).__name__} needs a MILP backend (build it "
                              "through a stack)", field="backend")
        self.backend: MilpBackend = components.backend
        self.model = components.model
        if config.probabilities == "model":
            if self.model is None:
                raise ConfigError(f"solver {self.name!r} predicts crossing probabilities "
                                  f"with a feasibility model and the stack names no "
                                  f"[model]; {TRAIN_HINT}", field="model")
            check_model(self.model, self.name)
        elif self.model is not None:  # a model loaded for nothing is a stack mistake
            raise ConfigError(f"solver {self.name!r} takes its crossing probabilities "
                              "from the simulator (probabilities = \"simulator\") and "
                              "uses no [model]; set probabilities = \"model\" in [solver] "
                              "or remove the [model] table", field="model")

    def solve(self, instance: MulticriteriaMission, context: SolveContextLike) -> Result:
        if not isinstance(instance, MulticriteriaMission):
            raise TypeError("multi-criteria solvers take a MulticriteriaMission, not "
                            f"{type(instance).__name__}")
        started = time.perf_counter()
        probability = (model_probabilities(instance, self.model)
                       if self.config.probabilities == "model"
                       else simulator_probabilities(instance))
        planner = FlowPlanner(instance, probability, self.backend)
        result = self.search(instance, planner, context)
        result.stats.update(planner.stats)
        result.stats.pop("last_status", None)
        result.stats["probabilities"] = self.config.probabilities
        result.stats["search_seconds"] = time.perf_counter() - started
        return result

    def search(self, instance: MulticriteriaMission, planner: FlowPlanner,
               context: SolveContextLike) -> Result:
        raise NotImplementedError

    def incumbent(self, instance: MulticriteriaMission, planner: FlowPlanner
                  ) -> tuple[list[int], float] | None:
        if not getattr(self.config, "probing", False):
            return None
        found = preference_walk(instance, planner.edge_probability)
        if found is not None:
            planner.stats["probe_distance"] = found[1]
        return found


def _solution(instance: MulticriteriaMission, point: PlanPoint) -> dict[str, Any]:
    ids = instance.terrain.graph.node_ids
    return {"path": [ids[v] for v in point.walk], "distance": point.distance,
            "expected_interventions": point.interventions}


def _objectives(point: PlanPoint) -> dict[str, float]:
    return {"distance": point.distance, "expected_interventions": point.interventions}


def _proof_stats(result: Result, points: list[PlanPoint]) -> Result:
    """Say which stage did not prove its part (the first unproven point's), if any."""
    stage = next((p.unproven_stage for p in points if not p.proven), None)
    if stage is not None:
        result.stats["unproven_stage"] = stage
    return result


def _none_found(planner: FlowPlanner, solver: str) -> Result:
    status = planner.stats.get("last_status")
    if status in ("infeasible", "infeasible_or_unbounded"):  # the flows are bounded
        limits = " within the crossing limits" if planner.limits is not None else ""
        return Result(status="infeasible", solver=solver,
                      message=f"no walk from start to dest visits every mandatory "
                              f"node{limits}")
    return Result(status="unknown", solver=solver,
                  message=f"the MILP backend returned no walk (status {status})")


def _point_result(instance: MulticriteriaMission, planner: FlowPlanner,
                  point: PlanPoint | None, solver: str, *, front: bool = False) -> Result:
    """The result of a planner that returns one walk: optimal when the planner proved
    it, its distance the objective (and the bound, once proven); ``front``: the walk is
    also the one-point Pareto front (a lexicographic optimum is Pareto-optimal)."""
    if point is None:
        return _none_found(planner, solver)
    pareto = [ParetoPoint(_objectives(point), _solution(instance, point))] if front else None
    return _proof_stats(Result(
        status="optimal" if point.proven else "feasible",
        solution=_solution(instance, point), objective=point.distance,
        bound=point.distance if point.proven else None, solver=solver,
        objectives=_objectives(point), pareto=pareto), [point])


class PcoSolver(MulticriteriaSolver):
    """PCO: the distance only (the thesis' baseline); its expected interventions are
    reported."""

    name = "pco"

    def search(self, instance: MulticriteriaMission, planner: FlowPlanner,
               context: SolveContextLike) -> Result:
        point = planner.shortest(context.deadline)
        return _point_result(instance, planner, point, self.name)


class PcmcoSolver(MulticriteriaSolver):
    """MLP + PCMCO: distance, then expected interventions at that distance."""

    name = "pcmco"

    def search(self, instance: MulticriteriaMission, planner: FlowPlanner,
               context: SolveContextLike) -> Result:
        point = planner.lexicographic(context.deadline,
                                      incumbent=self.incumbent(instance, planner),
                                      slack=float(self.config.distance_slack))
        # optimal only when every stage (distance, interventions, and with a slack
        # the shortest walk of those interventions) proved its part
        return _point_result(instance, planner, point, self.name, front=True)


class ParetoSolver(MulticriteriaSolver):
    """The front between distance and expected interventions, the chosen point as the
    solution."""

    name = "pareto"

    def search(self, instance: MulticriteriaMission, planner: FlowPlanner,
               context: SolveContextLike) -> Result:
        config = self.config
        complete = True
        if config.method == "enumerate":
            points = enumerated_front(instance, planner.edge_probability, config.max_steps)
            if not points:
                return Result(status="infeasible", solver=self.name,
                              message=f"no walk of at most {config.max_steps} edges "
                                      "visits every mandatory node")
        elif config.method == "weighted_sum":
            points = planner.weighted_sum(context.deadline, config.weights)
        else:
            points, complete = planner.front(context.deadline, config.step,
                                             incumbent=self.incumbent(instance, planner))
        if not points:
            return _none_found(planner, self.name)
        index = {"knee": knee_index(points), "distance": 0,
                 "interventions": int(np.argmin([p.interventions for p in points]))
                 }[config.choose]
        chosen = points[index]
        proven = complete and all(p.proven for p in points) and config.method == "epsilon"
        result = Result(
            status="optimal" if proven else "feasible", solution=_solution(instance, chosen),
            objective=chosen.distance, solver=self.name, objectives=_objectives(chosen),
            pareto=[ParetoPoint(_objectives(p), _solution(instance, p)) for p in points])
        result.stats.update({"front_size": len(points), "chosen_index": index,
                             "method": config.method, "front_complete": proven})
        return _proof_stats(result, points)
