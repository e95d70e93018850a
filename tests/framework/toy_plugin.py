"""A self-contained third-party plugin used by the framework tests and the docs.

It defines a toy problem (choose one item per group, minimize the total cost) and
an exhaustive solver for it, exactly as an outside distribution would.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from pathlib import Path

import maneuver
from maneuver.specs import ProblemSpec, SolverSpec


@dataclass(frozen=True)
class ToyInstance:
    """Groups of item costs: pick one item in each group."""

    groups: tuple[tuple[float, ...], ...]


def load_toy(path: Path) -> ToyInstance:
    """Parse ``{"groups": [[costs...], ...]}``."""
    data = json.loads(Path(path).read_text())
    groups = data.get("groups")
    if not isinstance(groups, list) or not all(isinstance(g, list) and g for g in groups):
        raise maneuver.InputError("expected a list of non-empty lists", source=str(path),
                                  field="groups", value=groups)
    return ToyInstance(tuple(tuple(float(c) for c in g) for g in groups))


@dataclass(frozen=True)
class ExhaustiveConfig:
    """``penalty`` is added to the objective (an option to validate from TOML)."""

    penalty: float = 0.0


class ExhaustiveSolver:
    """Tries every combination: exact and slow."""

    def __init__(self, config: ExhaustiveConfig, components: object) -> None:
        self.config = config

    def solve(self, instance: ToyInstance, context: object) -> maneuver.Result:
        best = min(itertools.product(*instance.groups), key=sum)
        cost = sum(best) + self.config.penalty
        return maneuver.Result(maneuver.Status.OPTIMAL, {"choice": list(best)}, cost, cost)


@maneuver.hookimpl
def maneuver_register_problems():
    return [ProblemSpec(name="toy", load_instance=load_toy, summary="toy choice problem")]


@maneuver.hookimpl
def maneuver_register_solvers():
    return [SolverSpec(name="toy_exhaustive", factory=ExhaustiveSolver, config=ExhaustiveConfig,
                       applies_to=("toy",))]
