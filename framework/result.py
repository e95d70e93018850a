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

from maneuver.errors import ResultFormatError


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
                "solution": _encode_deep(self.solution)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ParetoPoint:
        """Inverse of :meth:`to_dict`."""
        if not isinstance(data, dict):
            raise ResultFormatError("expected an object with 'objectives' and 'solution'",
                                    source="result", field="pareto", value=data)
        objectives = _expect(data, "objectives", dict, "an object") or {}
        return cls({k: _decode_number(v, f"pareto.objectives.{k}")
                    for k, v in objectives.items()},
                   _expect(data, "solution", dict, "an object"))


def _encode_number(value: float | None) -> float | str | None:
    if value is None:
        return None
    if isinstance(value, float) and not math.isfinite(value):
        return "inf" if value > 0 else ("-inf" if value < 0 else "nan")
    return value


def _encode_deep(value: Any) -> Any:
    """``value`` with every non-finite float, at any depth of dicts, lists and tuples,
    written as the string ``"inf"``, ``"-inf"`` or ``"nan"`` (JSON has no such
    numbers); numpy scalars become Python numbers."""
    if isinstance(value, float):
        return _encode_number(value)
    if isinstance(value, dict):
        return {key: _encode_deep(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_encode_deep(item) for item in value]
    if not isinstance(value, str | int | bool) and value is not None \
            and callable(getattr(value, "item", None)) and getattr(value, "shape", None) == ():
        return _encode_deep(value.item())  # a numpy scalar
    return value


_NON_FINITE = ("inf", "-inf", "nan")


def _decode_deep(value: Any) -> Any:
    """Inverse of :func:`_encode_deep` for stats: ``"inf"``/``"-inf"``/``"nan"`` at any
    depth become floats again."""
    if isinstance(value, str) and value in _NON_FINITE:
        return float(value)
    if isinstance(value, dict):
        return {key: _decode_deep(item) for key, item in value.items()}
    if isinstance(value, list):
        return [_decode_deep(item) for item in value]
    return value


def _decode_number(value: Any, field: str = "objective") -> float | None:
    """A number of a result's JSON: a JSON number, ``null``, or one of the strings
    ``"inf"``, ``"-inf"``, ``"nan"``; anything else is refused."""
    if value is None:
        return None
    if isinstance(value, str) and value.strip().lower() in _NON_FINITE:
        return float(value)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ResultFormatError('expected a number, null, "inf", "-inf" or "nan"',
                                source="result", field=field, value=value)
    return value


def _expect(data: dict[str, Any], key: str, types: type | tuple[type, ...],
            what: str) -> Any:
    value = data.get(key)
    if value is not None and not isinstance(value, types):
        raise ResultFormatError(f"expected {what} or null", source="result", field=key,
                                value=value)
    return value


def _format_value(value: float | None) -> str:
    if value is None:
        return "-"
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return f"{value:.6g}" if isinstance(value, float) else str(value)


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
            "solution": _encode_deep(self.solution),
            "stats": _encode_deep(dict(self.stats)),
            "solver": self.solver,
            "message": self.message,
        }
        if self.objectives is not None:
            data["objectives"] = {k: _encode_number(v) for k, v in self.objectives.items()}
        if self.pareto is not None:
            data["pareto"] = [point.to_dict() for point in self.pareto]
        return data

    def to_json(self, **kwargs: Any) -> str:
        """Serialize to JSON, always valid JSON: non-finite numbers, at any depth, are
        written as the strings ``"inf"``, ``"-inf"``, ``"nan"``."""
        kwargs["allow_nan"] = False
        return json.dumps(self.to_dict(), **kwargs)

    def to_text(self) -> str:
        """The readable form the CLI prints for any result: status, objective, bound
        and gap, the message, the solver, and the solution's top-level fields."""
        lines = [f"status: {self.status}"]
        if self.objective is not None:
            lines.append(f"objective: {_format_value(self.objective)}")
        if self.bound is not None:
            gap = self.gap
            lines.append(f"bound: {_format_value(self.bound)}"
                         + (f" (gap {gap:.2%})" if gap is not None else ""))
        if self.objectives:
            lines.append("objectives: " + ", ".join(
                f"{k}={_format_value(v)}" for k, v in self.objectives.items()))
        if self.pareto:
            lines.append(f"pareto: {len(self.pareto)} non-dominated solutions")
        if self.message:
            lines.append(f"message: {self.message}")
        if isinstance(self.solution, dict):
            for key, value in self.solution.items():
                text = json.dumps(_encode_deep(value), allow_nan=False, default=str)
                lines.append(f"{key}: {text if len(text) <= 200 else text[:197] + '...'}")
        if self.solver:
            lines.append(f"solver: {self.solver}")
        total = self.stats.get("total_seconds")
        if isinstance(total, int | float) and not isinstance(total, bool):
            lines.append(f"time: {total:.3f} s")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.to_text()

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Result:
        """Inverse of :meth:`to_dict`; a field of the wrong type is a
        :class:`~maneuver.errors.ResultFormatError` naming it."""
        if not isinstance(data, dict):
            raise ResultFormatError("expected a JSON object", source="result",
                                    value=type(data).__name__)
        if "status" not in data:
            raise ResultFormatError("missing (every result has a status)", source="result",
                                    field="status")
        status = data["status"]
        if not isinstance(status, str) or not status:
            raise ResultFormatError("a result's status must be a non-empty string",
                                    source="result", field="status", value=status)
        objectives = _expect(data, "objectives", dict, "an object")
        pareto = _expect(data, "pareto", list, "a list")
        stats = _expect(data, "stats", dict, "an object") or {}
        generic = Status._value2member_map_.get(status)
        return cls(
            status=generic if generic is not None else status,
            solution=_expect(data, "solution", dict, "an object"),
            objective=_decode_number(data.get("objective"), "objective"),
            bound=_decode_number(data.get("bound"), "bound"),
            stats=_decode_deep(stats),
            solver=_expect(data, "solver", str, "a string"),
            message=_expect(data, "message", str, "a string"),
            objectives=None if objectives is None else
            {k: _decode_number(v, f"objectives.{k}") for k, v in objectives.items()},
            pareto=None if pareto is None else [ParetoPoint.from_dict(p) for p in pareto],
        )

    @classmethod
    def from_json(cls, text: str | bytes) -> Result:
        """Inverse of :meth:`to_json`: refuses text that is not JSON, bare ``NaN`` /
        ``Infinity`` (not JSON) and fields of the wrong type, with a
        :class:`~maneuver.errors.ResultFormatError` (one line)."""
        if not isinstance(text, str | bytes | bytearray):
            raise ResultFormatError("expected JSON text", source="result",
                                    value=type(text).__name__)

        def refuse(constant: str) -> None:
            raise ResultFormatError(f"{constant} is not JSON; write the string "
                                    '"inf", "-inf" or "nan"', source="result")

        try:
            data = json.loads(text, parse_constant=refuse)
        except json.JSONDecodeError as error:
            raise ResultFormatError(f"not valid JSON: {error}", source="result") from None
        except RecursionError:
            raise ResultFormatError("nested too deeply", source="result") from None
        return cls.from_dict(data)
