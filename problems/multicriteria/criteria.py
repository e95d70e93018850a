"""The two criteria of a multi-criteria mission (thesis §5.2.3): the distance and the
expected number of human interventions, per arc and per walk.

A walk's expected interventions is ``Σ_a (1 - p_a) x_a`` over its traversals (an edge
driven twice counts twice, as the simulator draws once per traversal), where ``p_e`` is
the probability that edge ``e`` is crossed autonomously under the mission's weather.
The planner never sees the simulator's hidden traits: ``p`` comes from a provider,
either the learned MLP of §5.2.2 (what the thesis plans with) or, for tests and as a
reference, the simulator's true ``exp(-H)``.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np

from maneuver.errors import ConfigError, ModelError
from maneuver.problems.multicriteria.model import MulticriteriaMission
from maneuver.problems.multicriteria.simulator import crossing_probability

#: The architectures of the feasibility checkpoints (learning/networks.py).
FEASIBILITY_ARCHITECTURES = ("mlp-feasibility", "logreg-feasibility")


def edge_features(instance: MulticriteriaMission) -> np.ndarray:
    """``edges x 5``: ``rain, fog, wind, max_slope, distance`` (the learner's features,
    §5.2.1, in the order of ``learning.dataset.FEATURES``)."""
    terrain = instance.terrain
    m = terrain.graph.m
    weather = np.tile(np.asarray(instance.weather.as_tuple(), dtype=np.float64), (m, 1))
    return np.column_stack([weather, terrain.max_slope, terrain.distance])


def simulator_probabilities(instance: MulticriteriaMission) -> np.ndarray:
    """The simulator's true crossing probability of every edge (reads hidden traits)."""
    return crossing_probability(instance.terrain, instance.weather)


def model_probabilities(instance: MulticriteriaMission, model: Any) -> np.ndarray:
    """The crossing probability of every edge predicted by a loaded feasibility model
    (a ``LoadedModel`` of architecture ``mlp-feasibility`` or ``logreg-feasibility``)."""
    from maneuver.problems.multicriteria.learning.networks import predict

    probabilities = np.asarray(predict(model.module, edge_features(instance)),
                               dtype=np.float64).reshape(-1)
    # a NaN cost reaches HiGHS unchecked (and np.clip keeps NaN): refuse it here
    bad = ~np.isfinite(probabilities)
    if bad.any():
        edge = int(np.flatnonzero(bad)[0])
        raise ModelError(f"the model predicted {int(bad.sum())} non-finite crossing "
                         f"probabilities (first: edge {edge}) under weather "
                         f"{instance.weather.as_tuple()}; retrain the model or use "
                         "another checkpoint",
                         source=str(getattr(model, "location", "the stack's [model]")),
                         field="prediction", value=float(probabilities[edge]))
    return np.clip(probabilities, 0.0, 1.0)


def check_model(model: Any, solver: str) -> None:
    """Refuse a model of another architecture than the feasibility networks'."""
    architecture = getattr(model, "architecture", None)
    if architecture not in FEASIBILITY_ARCHITECTURES:
        raise ConfigError(f"solver {solver!r} takes a model of architecture "
                          f"{', '.join(FEASIBILITY_ARCHITECTURES)}, not {architecture!r}",
                          field="model.name", value=architecture)


def arc_edges(instance: MulticriteriaMission) -> np.ndarray:
    """The terrain's canonical edge of every arc of the mission's routing graph (the
    terrain without its excluded nodes and edges, itinerary ``constraints``): arc ``a``
    and arc ``a + m`` are the two directions of routing edge ``a`` (itinerary
    ``Graph``), which is terrain edge ``routing.edges[a]``."""
    mission = instance.mission
    graph = mission.routing_graph
    local = np.arange(graph.arc_tails.size, dtype=np.int64) % max(graph.m, 1)
    if not mission.constraints:
        return local
    return np.asarray(mission.routing.edges, dtype=np.int64)[local]


def arc_interventions(instance: MulticriteriaMission, edge_probability: np.ndarray
                      ) -> np.ndarray:
    """``1 - p`` of every arc: its expected interventions per traversal."""
    return 1.0 - np.asarray(edge_probability, dtype=np.float64)[arc_edges(instance)]


def walk_edges(instance: MulticriteriaMission, walk: Sequence[int]) -> list[int]:
    """The canonical edges of a walk of node indices, step by step."""
    terrain = instance.terrain
    return [terrain.edge_index(u, v) for u, v in itertools.pairwise(walk)]


def walk_criteria(instance: MulticriteriaMission, walk: Sequence[int],
                  edge_probability: np.ndarray) -> tuple[float, float]:
    """``(distance, expected interventions)`` of a walk of node indices."""
    edges = walk_edges(instance, walk)
    distance = float(instance.terrain.distance[edges].sum()) if edges else 0.0
    interventions = float((1.0 - edge_probability[edges]).sum()) if edges else 0.0
    return distance, interventions
