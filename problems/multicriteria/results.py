"""The readable answer of a multi-criteria solve (``ProblemSpec.format_result``)."""

from __future__ import annotations

from typing import Any

from maneuver.result import Result


def _number(value: Any, digits: int = 1) -> str:
    return f"{value:.{digits}f}" if isinstance(value, int | float) else "-"


def format_result(instance: Any, result: Result) -> str:
    """Status, the chosen walk and its two criteria, and the front's points."""
    lines = [f"status:  {result.status!s}"]
    if result.message:
        lines.append(f"reason:  {result.message}")
    if result.objectives:
        lines.append(f"distance: {_number(result.objectives.get('distance'))} m   "
                     "expected interventions: "
                     f"{_number(result.objectives.get('expected_interventions'), 3)}")
    if result.solution is not None:
        lines.append("path:    " + " ".join(str(v) for v in result.solution["path"]))
    if result.pareto and len(result.pareto) > 1:
        chosen = result.stats.get("chosen_index")
        lines.append(f"pareto front: {len(result.pareto)} points (distance m, expected "
                     "interventions)")
        for i, point in enumerate(result.pareto):
            mark = "  <- chosen" if i == chosen else ""
            lines.append(f"  {_number(point.objectives['distance'])}  "
                         f"{_number(point.objectives['expected_interventions'], 3)}{mark}")
    total = result.stats.get("total_seconds")
    lines.append(f"solver:  {result.solver}   time: {_number(total, 3)} s   "
                 f"(MILP solves {result.stats.get('milp_solves', 0)})")
    return "\n".join(lines)
