"""The DTNU problem's plugin: problem spec, the R-TDC solver, child orders, commands.

Every callable and option class is a :func:`~maneuver.specs.lazy` reference: registering
the problem imports none of its search code.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import fields

from maneuver.hookspecs import hookimpl
from maneuver.plugins.learning.requirements import NEEDS_TORCH
from maneuver.problems.dtnu.status import STATUSES
from maneuver.specs import (
    BenchmarkSpec,
    ChildOrderSpec,
    CommandSpec,
    HeuristicSpec,
    ModelSpec,
    ProblemSpec,
    SolverSpec,
    TrainerSpec,
    lazy_under,
)

PROBLEM = "dtnu"
ONLY = (PROBLEM,)
PACKAGE = "maneuver.problems.dtnu"
#: ``"module:name"`` under this problem's package, imported when first used.
_ref = lazy_under(PACKAGE)


#: The child orders that need no model (the MPNN's is in :mod:`.learning.specs`).
_CHILD_ORDERS = (
    ChildOrderSpec(name="progress_first", factory=_ref("components.solver:progress_first"),
                   applies_to=ONLY,
                   summary="schedules that satisfy constraints first, then the wait"),
    ChildOrderSpec(name="creation_order", factory=_ref("components.solver:creation_order"),
                   applies_to=ONLY,
                   summary="the thesis' baseline: controllables in order, then the wait"),
)


@hookimpl
def maneuver_register_problems() -> Iterable[ProblemSpec]:
    """Reactive scheduling of DTNUs under R-TDC (thesis ch. 6)."""
    return [ProblemSpec(
        name=PROBLEM,
        summary="R-TDC strategies for disjunctive temporal networks with uncertainty (ch. 6)",
        load_instance=_ref("cli:load_instance"),
        load_instances=_ref("cli:load_instances"),
        recognizes=_ref("cli:recognizes"),
        stacks_package="maneuver.problems.dtnu.stacks",
        examples_package="maneuver.problems.dtnu",
        default_stack="ts",
        format_result=_ref("cli:format_result"),
        add_generate_arguments=_ref("cli:add_generate_arguments"),
        generate=_ref("cli:generate"),
        demo=_ref("cli:demo"),
        statuses=STATUSES,
    )]


@hookimpl
def maneuver_register_solvers() -> Iterable[SolverSpec]:
    """The R-TDC tree search."""
    return [SolverSpec(name="rtdc", factory=_ref("components.solver:TreeSearchSolver"),
                       config=_ref("components.solver:TreeSearchOptions"),
                       applies_to=ONLY, uses=("backend", "child_order", "heuristics"),
                       backend_capabilities=("dtn",), default_backend="dtn_auto",
                       summary="R-TDC tree search (Algorithm 4) with validated strategies")]


@hookimpl
def maneuver_register_models() -> Iterable[ModelSpec]:
    """The MPNN of §6.2.4 (extra ``learn``)."""
    from maneuver.problems.dtnu.learning import specs

    return specs.model_specs()


@hookimpl
def maneuver_register_child_orders() -> Iterable[ChildOrderSpec]:
    """Orders of the d-OR children (the MPNN of §6.2.4 is one more): components with
    ``prepare(compiled_dtnu)``
    (:class:`~maneuver.problems.dtnu.solvers.ordering.ChildOrder`)."""
    from maneuver.problems.dtnu.learning import specs

    return [*_CHILD_ORDERS, *specs.child_order_specs()]


@hookimpl
def maneuver_register_heuristics() -> Iterable[HeuristicSpec]:
    """The child orders under their previous kind, for the ``[[heuristics]]`` tables of
    DTNU stack files written for the previous release (they warn, and go away in
    maneuver 0.3: write ``[child_order]``)."""
    from maneuver.problems.dtnu.learning import specs

    return [HeuristicSpec(**{f.name: getattr(order, f.name) for f in fields(order)}
                          | {"summary": f"deprecated: write [child_order] {order.name}"})
            for order in (*_CHILD_ORDERS, *specs.child_order_specs())]


@hookimpl
def maneuver_register_commands() -> Iterable[CommandSpec]:
    """``maneuver perroquet``."""
    return [CommandSpec(name="perroquet", add_arguments=_ref("cli:add_perroquet_arguments"),
                        run=_ref("cli:run_perroquet"),
                        summary="the perroquet convoy maneuver (thesis §1.1.3, §6.3)")]


@hookimpl
def maneuver_register_trainers() -> Iterable[TrainerSpec]:
    """``maneuver train dtnu``: randomized simulations (§6.2.5) and MPNN training."""
    return [TrainerSpec.from_module(PROBLEM, f"{PACKAGE}.experiments.trainer_cli",
                                    **NEEDS_TORCH,
                                    summary="randomized simulations and the MPNN guide of "
                                            "the R-TDC tree search (thesis §6.2.4-§6.2.6)")]


@hookimpl
def maneuver_register_benchmarks() -> Iterable[BenchmarkSpec]:
    """``maneuver bench dtnu``: thesis benchmarks B1-B3 (Figures 6.7-6.9 layout)."""
    return [BenchmarkSpec.from_module(PROBLEM, f"{PACKAGE}.experiments.bench",
                                      summary="R-TDC search on the thesis' DTNU benchmarks "
                                              "B1-B3")]
