"""The multi-criteria problem's plugin: its problem spec, the ``feasibility`` trainer and
the ``feasibility_mlp`` model (thesis ch. 5).

Registered through the same hooks as any plugin.  Every callable is a
:func:`~maneuver.specs.lazy` reference, so registering the problem imports neither
numpy nor torch (``maneuver --help`` stays fast).  No solver, stack or benchmark is
registered yet: the planning of §5.2.3 is not implemented (docs/problems/
multicriteria.md), so the problem declares no stacks and recognizes no file.
"""

from __future__ import annotations

from collections.abc import Iterable

from maneuver.hookspecs import hookimpl
from maneuver.specs import Lazy, ModelSpec, ProblemSpec, TrainerSpec, lazy

PROBLEM = "multicriteria"
ONLY = (PROBLEM,)
PACKAGE = "maneuver.problems.multicriteria"
#: The architecture of the ``feasibility_mlp`` model (learning/models.py ``MLP``).
MLP_ARCHITECTURE = "mlp-feasibility"


def _ref(target: str) -> Lazy:
    """``"module:name"`` under this problem's package, imported when first used."""
    return lazy(f"{PACKAGE}.{target}")


@hookimpl
def maneuver_register_problems() -> Iterable[ProblemSpec]:
    """Distance and autonomous feasibility on a terrain (thesis ch. 5); built on the
    itinerary's graph model, generators and shortest paths."""
    return [ProblemSpec(
        name=PROBLEM,
        summary="itinerary minimising distance and human interventions, with a learned "
                "autonomous feasibility (thesis ch. 5; simulator and learning only so far)",
        statuses=("optimal", "feasible", "infeasible", "unknown"),
        depends_on=("itinerary",),
    )]


@hookimpl
def maneuver_register_models() -> Iterable[ModelSpec]:
    """The feasibility MLP of §5.2.2 (extra ``learn``)."""
    return [ModelSpec(name="feasibility_mlp",
                      factory=_ref("learning.models:load_feasibility_mlp"),
                      config=lazy("maneuver.plugins.learning.models:ModelOptions"),
                      applies_to=ONLY, requires=("torch",), extra="learn",
                      architecture=MLP_ARCHITECTURE,
                      summary="MLP predicting autonomous feasibility of an edge from "
                              "weather, slope and distance (thesis §5.2.2)")]


@hookimpl
def maneuver_register_trainers() -> Iterable[TrainerSpec]:
    """``maneuver train feasibility``: simulated missions, then the MLP and its
    logistic-regression baseline (§5.2.1-5.2.2)."""
    from maneuver.problems.multicriteria.learning.trainer_cli import trainer_specs

    return trainer_specs()
