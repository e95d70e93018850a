"""The itinerary problem's plugin: its problem spec, solvers, bounds, heuristics, benchmark.

Registered through the same hooks as any third-party plugin (ARCHITECTURE: the
plugin system).
"""

from __future__ import annotations

from collections.abc import Iterable

from maneuver.hookspecs import hookimpl
from maneuver.problems.itinerary import cli
from maneuver.problems.itinerary.components.bounds import MinimumSpanningTreeBound, ZetaBound
from maneuver.problems.itinerary.components.heuristics import (
    LocalSearchOptions,
    NearestNeighbourTwoOpt,
)
from maneuver.problems.itinerary.components.milp_solvers import (
    AutomaticOptions,
    AutomaticSolver,
    ClosureMilpSolver,
    FlowModelSolver,
    FlowOptions,
)
from maneuver.problems.itinerary.components.solvers import (
    AStarOptions,
    AStarSolver,
    BranchAndBoundOptions,
    BranchAndBoundSolver,
    DynamicProgrammingOptions,
    DynamicProgrammingSolver,
)
from maneuver.specs import (
    BenchmarkSpec,
    BoundSpec,
    HeuristicSpec,
    NoOptions,
    ProblemSpec,
    SolverSpec,
)

PROBLEM = "itinerary"
ONLY = (PROBLEM,)

#: What a problem building on this one may import (docs/architecture.md, "Problems that
#: build on problems"): the graph and mission model, their files, the per-graph
#: shortest paths, the per-mission preparation, and the solver cores.
PUBLIC_MODULES = (
    "model",
    "io",
    "graph_formats",
    "generators",
    "shortest_paths",
    "prepared",
    "terminals",
    "results",
    "solvers",
    "components",
)


@hookimpl
def maneuver_register_problems() -> Iterable[ProblemSpec]:
    """The itinerary with mandatory nodes (thesis ch. 3)."""
    return [ProblemSpec(
        name=PROBLEM,
        summary="shortest walk from start to dest through every mandatory node (thesis ch. 3)",
        load_instance=cli.load_instance,
        recognizes=cli.recognizes,
        statuses=("optimal", "feasible", "infeasible", "unknown"),
        public_modules=PUBLIC_MODULES,
        stacks_package="maneuver.problems.itinerary.stacks",
        default_stack="default",
        format_result=cli.format_result,
        add_generate_arguments=cli.add_generate_arguments,
        generate=cli.generate,
        demo=cli.demo,
    )]


@hookimpl
def maneuver_register_solvers() -> Iterable[SolverSpec]:
    """Exact itinerary solvers."""
    return [
        SolverSpec(name="auto", factory=AutomaticSolver, exact=True, config=AutomaticOptions,
                   applies_to=ONLY, uses=("backend",),
                   backend_capabilities=("milp", "lp_duals"), default_backend="highs",
                   summary="Held-Karp for few mandatory nodes, closure MILP for many"),
        SolverSpec(name="dp", factory=DynamicProgrammingSolver, exact=True,
                   config=DynamicProgrammingOptions, applies_to=ONLY,
                   summary="Held-Karp dynamic programming over subsets of mandatory nodes"),
        SolverSpec(name="bnb", factory=BranchAndBoundSolver, exact=True,
                   config=BranchAndBoundOptions, applies_to=ONLY, uses=("bound", "heuristics"),
                   summary="depth-first branch and bound on the mandatory search tree"),
        SolverSpec(name="astar", factory=AStarSolver, exact=True, config=AStarOptions,
                   applies_to=ONLY,
                   summary="A* on the planning domain of Table 3.4 with the MST heuristic"),
        SolverSpec(name="flow", factory=FlowModelSolver, exact=True, config=FlowOptions,
                   applies_to=ONLY,
                   uses=("backend",), backend_capabilities=("milp",),
                   default_backend="highs",
                   summary="flow model on the graph (integer flows, connectivity) on a MILP"),
        SolverSpec(name="closure_milp", factory=ClosureMilpSolver, exact=True, config=NoOptions,
                   applies_to=ONLY, uses=("backend", "heuristics"),
                   backend_capabilities=("milp", "lp_duals"), default_backend="highs",
                   summary="subtour-cut MILP on the metric closure of the terminals"),
    ]


@hookimpl
def maneuver_register_bounds() -> Iterable[BoundSpec]:
    """Admissible remaining-cost bounds for the mandatory search tree."""
    return [
        BoundSpec(name="zeta", factory=ZetaBound, applies_to=ONLY,
                  summary="Eq. 3.11: half the two cheapest links of each remaining node"),
        BoundSpec(name="mst", factory=MinimumSpanningTreeBound, applies_to=ONLY,
                  summary="MST of the remaining nodes plus cheapest links in and out"),
    ]


@hookimpl
def maneuver_register_heuristics() -> Iterable[HeuristicSpec]:
    """Initial incumbents (upper bounds)."""
    return [
        HeuristicSpec(name="nearest_neighbour_two_opt", factory=NearestNeighbourTwoOpt,
                      config=LocalSearchOptions, applies_to=ONLY,
                      summary="nearest neighbour order improved by 2-opt and or-opt"),
    ]


@hookimpl
def maneuver_register_benchmarks() -> Iterable[BenchmarkSpec]:
    """``maneuver bench itinerary``: thesis Table 3.5 and the large-|M| scaling table."""
    from maneuver.problems.itinerary import bench

    return [BenchmarkSpec(name=PROBLEM, factory=lambda config: None,
                          add_arguments=bench.add_arguments, run=bench.run,
                          summary="exact solvers: thesis Table 3.5 layout and scaling")]
