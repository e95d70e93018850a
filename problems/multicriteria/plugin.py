"""The multi-criteria problem's plugin: its problem spec (mission files, stacks, the
shipped example and its demo), the planners ``pco``, ``pcmco`` and ``pareto`` (thesis
§5.2.3), the ``feasibility`` trainer and the ``feasibility_mlp`` model (thesis ch. 5).

Registered through the same hooks as any plugin.  Every callable is a
:func:`~maneuver.specs.lazy` reference, so registering the problem imports neither
numpy nor torch (``maneuver --help`` stays fast).  ``maneuver bench multicriteria``
is thesis Tables 5.1-5.2 (bench.py).
"""

from __future__ import annotations

from collections.abc import Iterable

from maneuver.hookspecs import hookimpl
from maneuver.plugins.learning.requirements import NEEDS_TORCH
from maneuver.problems.itinerary.route_features import ROUTE_FEATURES
from maneuver.specs import (
    BenchmarkSpec,
    ModelSpec,
    ProblemSpec,
    SolverSpec,
    TrainerSpec,
    lazy,
    lazy_under,
)

PROBLEM = "multicriteria"
ONLY = (PROBLEM,)
PACKAGE = "maneuver.problems.multicriteria"
#: The architecture of the ``feasibility_mlp`` model (learning/networks.py ``MLP``).
MLP_ARCHITECTURE = "mlp-feasibility"
#: ``"module:name"`` under this problem's package, imported when first used.
_ref = lazy_under(PACKAGE)


@hookimpl
def maneuver_register_problems() -> Iterable[ProblemSpec]:
    """Distance and autonomous feasibility on a terrain (thesis ch. 5); built on the
    itinerary's graph model, generators and shortest paths."""
    return [ProblemSpec(
        name=PROBLEM,
        summary="itinerary minimising distance and human interventions, with a learned "
                "autonomous feasibility (thesis ch. 5)",
        load_instance=_ref("cli:load_instance"),
        recognizes=_ref("cli:recognizes"),
        format_result=_ref("cli:format_result"),
        statuses=("optimal", "feasible", "infeasible", "unknown"),
        depends_on=("itinerary",),
        stacks_package=f"{PACKAGE}.stacks",
        examples_package=PACKAGE,
        default_stack="pco",
        instance_features=_ref("model:mission_features"),
        add_generate_arguments=_ref("cli:add_generate_arguments"),
        generate=_ref("cli:generate"),
        demo=_ref("cli:demo"),
        # the itinerary's pictures: the map with the chosen walk, the front beside it
        solve_options=("plot", "geojson"),
        write_output=lazy("maneuver.problems.itinerary.pictures.outputs:write_output"),
        check_output=lazy("maneuver.problems.itinerary.pictures.outputs:check_output"),
    )]


@hookimpl
def maneuver_register_solvers() -> Iterable[SolverSpec]:
    """The planners of §5.2.3 on the itinerary's flow model, on any ``milp`` backend."""
    # every planner runs the itinerary's flow model on the routing graph: all the route
    # constraints of the itinerary problem hold
    common = {"applies_to": ONLY, "backend_capabilities": ("milp",),
              "default_backend": "highs", "supports": ROUTE_FEATURES}
    return [
        SolverSpec(name="pco", factory=_ref("components.solvers:PcoSolver"),
                   config=_ref("components.solvers:PcoOptions"), exact=True,
                   uses=("backend", "model"),  # with probabilities = "model"
                   summary="PCO: shortest walk by the flow model; its expected "
                           "interventions reported (§5.2.3)", **common),
        SolverSpec(name="pcmco", factory=_ref("components.solvers:PcmcoSolver"),
                   config=_ref("components.solvers:PcmcoOptions"), exact=True,
                   uses=("backend", "model"),
                   summary="PCMCO: distance, then expected interventions at that "
                           "distance (lexicographic, Pareto-optimal; §5.2.3)", **common),
        SolverSpec(name="pareto", factory=_ref("components.solvers:ParetoSolver"),
                   config=_ref("components.solvers:ParetoOptions"), exact=True,
                   uses=("backend", "model"),
                   summary="the Pareto front distance / expected interventions "
                           "(ε-constraint, weighted sum), knee point chosen", **common),
    ]


@hookimpl
def maneuver_register_models() -> Iterable[ModelSpec]:
    """The feasibility MLP of §5.2.2 (extra ``learn``)."""
    return [ModelSpec(name="feasibility_mlp",
                      factory=_ref("components.feasibility_model:load_feasibility_model"),
                      config=lazy("maneuver.plugins.learning.models:ModelOptions"),
                      applies_to=ONLY, **NEEDS_TORCH,
                      architecture=MLP_ARCHITECTURE,
                      summary="MLP predicting autonomous feasibility of an edge from "
                              "weather, slope and distance (thesis §5.2.2)")]


@hookimpl
def maneuver_register_trainers() -> Iterable[TrainerSpec]:
    """``maneuver train feasibility``: simulated missions, then the MLP and its
    logistic-regression baseline (§5.2.1-5.2.2)."""
    return [TrainerSpec.from_module("feasibility", f"{PACKAGE}.experiments.trainer_cli",
                                    **NEEDS_TORCH,
                                    summary="simulate missions and train the "
                                            "autonomous-feasibility MLP (thesis §5.2.1-5.2.2)")]


@hookimpl
def maneuver_register_benchmarks() -> Iterable[BenchmarkSpec]:
    """``maneuver bench multicriteria``: PCO vs MLP + PCMCO per weather class, thesis
    Tables 5.1-5.2 layout (§5.2.4)."""
    return [BenchmarkSpec.from_module(PROBLEM, f"{PACKAGE}.experiments.bench",
                                      summary="PCO vs MLP + PCMCO per weather class: thesis "
                                              "Tables 5.1-5.2 layout, Pareto fronts")]
