"""An open, seeded stand-in for the thesis' vehicle simulator (thesis §5.2.1).

The thesis sends its vehicle through a proprietary 3D simulator (4d Virtualiz) and
records the edges where autonomous driving failed (the vehicle got stuck or ran past a
timeout).  This module plays the same role with a documented rule: for an edge ``e``
of a :class:`~maneuver.problems.multicriteria.terrain.Terrain` under a
:class:`~maneuver.problems.multicriteria.weather.Weather`, the vehicle crosses
autonomously with probability ``exp(-H)``, where the hazard ``H`` sums the terms
below (``ramp(x, a, b)`` is 0 below ``a``, 1 above ``b``, linear between):

- base: ``BASE_HAZARD + ROUGHNESS_HAZARD * roughness``;
- mud (rain on slopes): ``MUD_HAZARD * ramp(rain - MUD_RAIN[surface], 0, MUD_SPAN) *
  ramp(slope, *MUD_SLOPE) * (0.6 + 0.8 * roughness)``: rain beyond what the surface
  drains turns it to mud, and mud only stops the vehicle where the edge climbs;
- fog (perception on long edges): ``FOG_HAZARD * ramp(fog, *FOG_LEVEL) *
  ramp(distance, *FOG_DISTANCE) * FOG_COVER[cover]``: the lidar loses the landmarks
  of a long section in thick fog, worse under trees;
- wind (exposed edges): ``WIND_HAZARD * ramp(wind, *WIND_LEVEL) *
  WIND_EXPOSURE[cover] * (0.5 + ramp(slope, *WIND_SLOPE))``: gusts on open ground,
  worst on steep ridges;
- steepness: ``STEEP_HAZARD * ramp(slope, *STEEP_SLOPE)``: near the climbing limit of
  the vehicle, whatever the weather.

Each traversal draws ``u`` uniform in ``[0, 1)`` and succeeds when ``u < exp(-H)``:
an edge crossed twice is two draws (the thesis counts interventions per traversal).

Why the label is learnable only in part from ``(rain, fog, wind, max slope,
distance)`` (§5.2.1-5.2.2: 79% for the MLP, 71% for a logistic regression): the
surface, cover and roughness are hidden from the learner, and the draw is random, so
even the best predictor errs (85% right when the hidden traits are known, measured on
simulated missions; less without); and every weather term acts only jointly with a
terrain quantity (rain with slope, fog with distance, wind with exposure) past a
threshold, an interaction that a linear model of the five features cannot express,
hence the gap between the two models.  The constants were tuned so that, on uniform
random weathers, an MLP gets about 80% and a logistic regression about 72%
(docs/problems/multicriteria.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.multicriteria.terrain import COVERS, SURFACES, Terrain
from maneuver.problems.multicriteria.weather import Weather

BASE_HAZARD = 0.02
ROUGHNESS_HAZARD = 0.08
#: Rain intensity each surface drains before it turns to mud (paved never does).
MUD_RAIN = {"paved": 11.0, "gravel": 6.0, "dirt": 4.0, "clay": 2.0}
MUD_SPAN = 3.0
MUD_HAZARD = 5.0
MUD_SLOPE = (6.0, 16.0)
FOG_HAZARD = 5.0
FOG_LEVEL = (4.0, 8.0)
FOG_DISTANCE = (300.0, 700.0)
FOG_COVER = {"open": 0.8, "sparse": 1.0, "forest": 1.4}
WIND_HAZARD = 2.0
WIND_LEVEL = (6.0, 9.0)
WIND_EXPOSURE = {"open": 1.0, "sparse": 0.5, "forest": 0.15}
WIND_SLOPE = (10.0, 25.0)
STEEP_HAZARD = 6.0
STEEP_SLOPE = (24.0, 32.0)

_MUD_RAIN = np.array([MUD_RAIN[name] for name in SURFACES])
_FOG_COVER = np.array([FOG_COVER[name] for name in COVERS])
_WIND_EXPOSURE = np.array([WIND_EXPOSURE[name] for name in COVERS])


def ramp(x: np.ndarray | float, low: float, high: float) -> np.ndarray:
    """0 below ``low``, 1 above ``high``, linear between."""
    return np.clip((np.asarray(x, dtype=np.float64) - low) / (high - low), 0.0, 1.0)


def hazard(terrain: Terrain, weather: Weather,
           edges: np.ndarray | Sequence[int] | None = None) -> np.ndarray:
    """The hazard ``H`` of ``edges`` (canonical indices; ``None``: every edge)."""
    index = slice(None) if edges is None else np.asarray(edges, dtype=np.int64)
    slope = terrain.max_slope[index]
    distance = terrain.distance[index]
    surface = terrain.surface[index].astype(np.int64)
    cover = terrain.cover[index].astype(np.int64)
    rough = terrain.roughness[index]
    total = BASE_HAZARD + ROUGHNESS_HAZARD * rough
    total = total + MUD_HAZARD * ramp(weather.rain - _MUD_RAIN[surface], 0.0, MUD_SPAN) \
        * ramp(slope, *MUD_SLOPE) * (0.6 + 0.8 * rough)
    total = total + FOG_HAZARD * ramp(weather.fog, *FOG_LEVEL) \
        * ramp(distance, *FOG_DISTANCE) * _FOG_COVER[cover]
    total = total + WIND_HAZARD * ramp(weather.wind, *WIND_LEVEL) * _WIND_EXPOSURE[cover] \
        * (0.5 + ramp(slope, *WIND_SLOPE))
    return total + STEEP_HAZARD * ramp(slope, *STEEP_SLOPE)


def crossing_probability(terrain: Terrain, weather: Weather,
                         edges: np.ndarray | Sequence[int] | None = None) -> np.ndarray:
    """The probability ``exp(-H)`` that the vehicle crosses each edge autonomously."""
    return np.exp(-hazard(terrain, weather, edges))


@dataclass(frozen=True)
class Traversal:
    """One edge driven: step ``step`` of the path, from node ``tail`` to ``head`` (ids),
    canonical edge ``edge``, its crossing probability, the uniform draw and the
    outcome (``success = draw < probability``)."""

    step: int
    tail: Any
    head: Any
    edge: int
    probability: float
    draw: float
    success: bool


@dataclass(frozen=True)
class DriveReport:
    """A mission driven along a path: every traversal in order (§5.2.1: the set ``Q``
    of failed edges is :attr:`failed`); ``distance`` sums the traversed edges."""

    weather: Weather
    path: tuple[Any, ...]
    traversals: tuple[Traversal, ...]
    distance: float

    @property
    def failed(self) -> list[Traversal]:
        """The traversals that needed a human (repeated traversals counted)."""
        return [t for t in self.traversals if not t.success]

    @property
    def interventions(self) -> int:
        """How many times a human had to drive."""
        return sum(1 for t in self.traversals if not t.success)


def path_edges(terrain: Terrain, path: Sequence[Any], source: str | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
    """``(node indices, canonical edge per step)`` of a path of node ids; an unknown node
    or two consecutive nodes without an edge is an InputError naming the step."""
    graph = terrain.graph
    indices = []
    for step, node in enumerate(path):
        if isinstance(node, bool) or not isinstance(node, int | str | np.integer) \
                or node not in graph:
            raise InputError(f"unknown node{graph.node_hint(node)}", source=source,
                             field=f"path[{step}]", value=node)
        indices.append(graph.index[node])
    edges = []
    for step in range(len(indices) - 1):
        try:
            edges.append(terrain.edge_index(indices[step], indices[step + 1]))
        except InputError:
            raise InputError(f"no edge between {path[step]!r} and {path[step + 1]!r}",
                             source=source, field=f"path[{step + 1}]",
                             value=path[step + 1]) from None
    return np.array(indices, dtype=np.int64), np.array(edges, dtype=np.int64)


def drive_edges(terrain: Terrain, edges: np.ndarray, weather: Weather,
                rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(probabilities, draws, successes)`` of driving ``edges`` in order: one uniform
    draw per traversal from ``rng`` (the vectorised core of :func:`drive`)."""
    probabilities = crossing_probability(terrain, weather, edges)
    draws = rng.random(len(edges))
    return probabilities, draws, draws < probabilities


def drive(terrain: Terrain, path: Sequence[Any], weather: Weather,
          rng: np.random.Generator | int) -> DriveReport:
    """Drive ``path`` (node ids, consecutive nodes adjacent) under ``weather``; ``rng``
    (a generator or an int seed) draws the outcomes, so a seed replays the drive."""
    generator = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    indices, edges = path_edges(terrain, path)
    probabilities, draws, successes = drive_edges(terrain, edges, weather, generator)
    ids = terrain.graph.node_ids
    traversals = tuple(
        Traversal(step=step, tail=ids[indices[step]], head=ids[indices[step + 1]],
                  edge=int(edges[step]), probability=float(probabilities[step]),
                  draw=float(draws[step]), success=bool(successes[step]))
        for step in range(len(edges)))
    return DriveReport(weather=weather, path=tuple(path), traversals=traversals,
                       distance=float(terrain.distance[edges].sum()))
