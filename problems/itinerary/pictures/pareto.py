"""The Pareto front of a multi-criteria result, drawn in its own panel (thesis §5.2.3).

Why not :func:`maneuver.problems.multicriteria.experiments.bench_report.plot`: it writes whole
benchmark figures from CSV rows, and the itinerary may not import the multi-criteria
problem at all (docs/architecture.md, "Problems that build on problems": the dependency
runs the other way).  So this panel reads only what :class:`~maneuver.result.Result`
carries, ``result.pareto``, and marks the knee by the rule the multi-criteria planner
documents (both criteria scaled to ``[0, 1]``, the point farthest below the chord of
the two extremes; the shortest one with fewer than three points) and the point the
solver chose (``stats["chosen_index"]``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from maneuver.result import Result

FRONT_COLOUR = "#1f77b4"


def front_points(result: Result) -> tuple[tuple[str, str], np.ndarray] | None:
    """``((x name, y name), k x 2 array)`` of the front, in the result's order, or
    ``None`` when the result has no front of two criteria to draw."""
    points = result.pareto or []
    if len(points) < 1:
        return None
    names = list(points[0].objectives)
    if len(names) < 2:
        return None
    x_name, y_name = names[0], names[1]
    values = []
    for point in points:
        x, y = point.objectives.get(x_name), point.objectives.get(y_name)
        if not all(isinstance(v, int | float) and math.isfinite(v) for v in (x, y)):
            return None
        values.append((float(x), float(y)))
    return (x_name, y_name), np.array(values, dtype=float)


def knee_position(values: np.ndarray) -> int:
    """The knee of a front (rows ``(x, y)``, both minimised): scaled to ``[0, 1]``, the
    point farthest below the chord ``x + y = 1``; the one of least ``x`` with fewer than
    three points."""
    if len(values) < 3:
        return int(np.argmin(values[:, 0]))
    spans = np.maximum(values.max(axis=0) - values.min(axis=0), 1e-12)
    scaled = (values - values.min(axis=0)) / spans
    return int(np.argmax(1.0 - scaled[:, 0] - scaled[:, 1]))


def draw_front(axis: Any, result: Result) -> bool:
    """Draw the front of ``result`` on ``axis`` (knee and chosen point marked); ``False``
    when there is nothing to draw."""
    front = front_points(result)
    if front is None:
        return False
    (x_name, y_name), values = front
    order = np.argsort(values[:, 0], kind="stable")
    axis.plot(values[order, 0], values[order, 1], marker="o", color=FRONT_COLOUR,
              label=f"Pareto front ({len(values)} points)", zorder=2)
    knee = knee_position(values)
    axis.scatter([values[knee, 0]], [values[knee, 1]], s=160, facecolors="none",
                 edgecolors="#d62728", linewidths=2, label="knee", zorder=3)
    chosen = result.stats.get("chosen_index")
    if isinstance(chosen, int) and not isinstance(chosen, bool) and 0 <= chosen < len(values):
        axis.scatter([values[chosen, 0]], [values[chosen, 1]], marker="*", s=140,
                     color="#2ca02c", label="chosen", zorder=4)
    axis.set_xlabel(x_name.replace("_", " "))
    axis.set_ylabel(y_name.replace("_", " "))
    axis.set_title("Pareto front")
    axis.grid(True, alpha=0.3)
    axis.legend(loc="upper right", fontsize=8)
    return True
