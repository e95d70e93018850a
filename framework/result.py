"""The one answer type every solver returns (ARCHITECTURE: the path of a solve).

A :class:`Result` is plain data: it serializes to JSON and back without loss, so
the CLI, the benchmarks and any service print the same thing.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any


class Status(StrEnum):
    """How much a result proves, for optimisation problems.

    A problem may declare other statuses (``ProblemSpec.statuses``; the DTNU problem
    answers ``controllable`` / ``not_controllable``): ``Result.status`` is any
    string the problem declares, and ``Stack.solve`` refuses an undeclared one.
    """

    OPTIMAL = "optimal"
    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    UNKNOWN = "unknown"


@dataclass
class ParetoPoint:
    """One non-dominated solution of a multi-objective result: its objective vector
    (named, as in :attr:`Result.objectives`) and its problem-specific solution."""

    objectives: dict[str, float]
    solution: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain-data view (JSON-ready)."""
        return {"objectives": {k: _encode_number(v) for k, v in self.objectives.items()},
                "solution": self.solution}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ParetoPoint:
        """Inverse of :meth:`to_dict`."""
        return cls({k: _decode_number(v) for k, v in (data.get("objectives") or {}).items()},
                   data.get("solution"))


def _encode_number(value: float | None) -> float | str | None:
    if value is None:
        return None
    if isinstance(value, float) and not math.isfinite(value):
        return "inf" if value > 0 else ("-inf" if value < 0 else "nan")
    return value


_NON_FINITE = ("inf", "-inf", "nan")


def _decode_number(value: Any) -> float | None:
    if value is None:
        return None
    if isinstance(value, str):
        return float(value)
    return value


@dataclass
class Result:
    """Outcome of ``Stack.solve``.

    ``solution`` holds problem-specific plain data (for itineraries ``path``,
    ``order`` and ``cost``); ``stats`` holds counters (``nodes``, ``backtracks``,
    ``leaf_solves``...) and seconds per phase (keys ending in ``_seconds``).

    A problem with several criteria (thesis ch. 5: distance against autonomous
    feasibility) sets ``objectives``, the named objective vector of ``solution``, and
    ``pareto``, the non-dominated solutions found; ``objective``/``bound``/``gap``
    stay the scalar view (the primary objective) and keep their meaning.
    """

    status: str
    solution: dict[str, Any] | None = None
    objective: float | None = None
    bound: float | None = None
    stats: dict[str, Any] = field(default_factory=dict)
    solver: str | None = None
    message: str | None = None
    objectives: dict[str, float] | None = None
    pareto: list[ParetoPoint] | None = None

    @property
    def gap(self) -> float | None:
        """Relative optimality gap ``(objective - bound) / max(|objective|, 1e-9)``."""
        if self.objective is None or self.bound is None:
            return None
        if not (math.isfinite(self.objective) and math.isfinite(self.bound)):
            return None
        return max(0.0, self.objective - self.bound) / max(abs(self.objective), 1e-9)

    def to_dict(self) -> dict[str, Any]:
        """Plain-data view (JSON-ready)."""
        data = {
            "status": str(self.status),
            "objective": _encode_number(self.objective),
            "bound": _encode_number(self.bound),
            "gap": self.gap,
            "solution": self.solution,
            "stats": {k: _encode_number(v) if isinstance(v, float) else v
                      for k, v in self.stats.items()},
            "solver": self.solver,
            "message": self.message,
        }
        if self.objectives is not None:
            data["objectives"] = {k: _encode_number(v) for k, v in self.objectives.items()}
        if self.pareto is not None:
            data["pareto"] = [point.to_dict() for point in self.pareto]
        return data

    def to_json(self, **kwargs: Any) -> str:
        """Serialize to JSON (``inf`` is written as the string ``"inf"``)."""
        return json.dumps(self.to_dict(), **kwargs)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Result:
        """Inverse of :meth:`to_dict`."""
        status = data["status"]
        if not isinstance(status, str) or not status:
            raise ValueError(f"a result's status must be a non-empty string, got {status!r}")
        objectives = data.get("objectives")
        pareto = data.get("pareto")
        generic = Status._value2member_map_.get(status)
        return cls(
            status=generic if generic is not None else status,
            solution=data.get("solution"),
            objective=_decode_number(data.get("objective")),
            bound=_decode_number(data.get("bound")),
            stats={k: _decode_number(v) if v in _NON_FINITE else v
                   for k, v in (data.get("stats") or {}).items()},
            solver=data.get("solver"),
            message=data.get("message"),
            objectives=None if objectives is None else
            {k: _decode_number(v) for k, v in objectives.items()},
            pareto=None if pareto is None else [ParetoPoint.from_dict(p) for p in pareto],
        )

    @classmethod
    def from_json(cls, text: str) -> Result:
        """Inverse of :meth:`to_json`."""
        return cls.from_dict(json.loads(text))
