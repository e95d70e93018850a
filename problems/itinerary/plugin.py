"""The itinerary problem's plugin: its problem spec, solvers, bounds, heuristics, benchmark.

Registered through the same hooks as any third-party plugin (ARCHITECTURE: the
plugin system).  Every callable and option class is a :func:`~maneuver.specs.lazy`
reference, so registering the problem imports none of its solvers (nor numpy).
"""

from __future__ import annotations

from collections.abc import Iterable

from maneuver.hookspecs import hookimpl
from maneuver.plugins.learning.requirements import NEEDS_TORCH
from maneuver.problems.itinerary.route_features import EXCLUSIONS, ROUTE_FEATURES
from maneuver.specs import (
    BenchmarkSpec,
    BoundSpec,
    CommandSpec,
    HeuristicSpec,
    Lazy,
    ModelSpec,
    NoOptions,
    ProblemSpec,
    SolverSpec,
    TrainerSpec,
    lazy,
    lazy_under,
)

PROBLEM = "itinerary"
ONLY = (PROBLEM,)
PACKAGE = "maneuver.problems.itinerary"
#: ``"module:name"`` under this problem's package, imported when first used.
_ref = lazy_under(PACKAGE)


def _cli(name: str) -> Lazy:
    return _ref(f"cli:{name}")

#: What a problem building on this one may import (docs/architecture.md, "Problems that
#: build on problems"): the graph and mission model, the route constraints, their files,
#: the per-graph shortest paths, the per-mission preparation, the solver cores, and the
#: maps and elevation models (a terrain's slopes feed the multi-criteria problem).
PUBLIC_MODULES = (
    "model",
    "constraints",
    "formats",
    "generators",
    "paths",
    "route_features",
    "results",
    "solvers",
    "components",
    "learning",
    "maps",
    "terrain",
    "pictures",
)


@hookimpl
def maneuver_register_problems() -> Iterable[ProblemSpec]:
    """The itinerary with mandatory nodes (thesis ch. 3)."""
    return [ProblemSpec(
        name=PROBLEM,
        summary="shortest walk from start to dest through every mandatory node (thesis ch. 3)",
        load_instance=_cli("load_instance"),
        recognizes=_cli("recognizes"),
        statuses=("optimal", "feasible", "infeasible", "unknown"),
        public_modules=PUBLIC_MODULES,
        stacks_package="maneuver.problems.itinerary.stacks",
        examples_package="maneuver.problems.itinerary",
        default_stack="default",
        format_result=_cli("format_result"),
        add_generate_arguments=_cli("add_generate_arguments"),
        generate=_cli("generate"),
        demo=_cli("demo"),
        instance_features=_ref("constraints:mission_features"),
        solve_options=("weight", "plot", "geojson", "dem"),
        write_output=_ref("pictures.outputs:write_output"),
        check_output=_ref("pictures.outputs:check_output"),
    )]


@hookimpl
def maneuver_register_commands() -> Iterable[CommandSpec]:
    """``maneuver import`` (road maps in), ``maneuver plot`` (pictures out), ``maneuver
    serve`` (the online phase as an HTTP service, thesis §1.1)."""
    return [
        CommandSpec.from_module("import", f"{PACKAGE}.maps.import_cli",
                                summary="convert a road map (OSMnx GraphML, OSM XML, TNTP) "
                                        "into maneuver's graph file"),
        CommandSpec.from_module("plot", f"{PACKAGE}.pictures.plot_cli",
                                summary="draw a solved itinerary (PNG/SVG) and write it as "
                                        "GeoJSON"),
        CommandSpec.from_module("serve", f"{PACKAGE}.service.cli",
                                requires=("fastapi", "uvicorn"), extra="serve",
                                summary="answer itinerary requests over HTTP with an "
                                        "operator page (extra 'serve')"),
    ]


SOLVERS = "components.solvers"
MILP_SOLVERS = "components.milp_solvers"
LOCAL = "components.local_search"
LOCAL_SOLVER = "components.local_solver"
AUTOMATIC = "components.automatic"


@hookimpl
def maneuver_register_solvers() -> Iterable[SolverSpec]:
    """Exact itinerary solvers."""
    return [
        SolverSpec(name="auto", factory=_ref(f"{AUTOMATIC}:AutomaticSolver"),
                   config=_ref(f"{AUTOMATIC}:AutomaticOptions"), exact=True,
                   applies_to=ONLY, supports=ROUTE_FEATURES, uses=("backend", "heuristics"),
                   backend_capabilities=("milp", "lp_duals"), default_backend="highs",
                   summary="the best method for the instance: Held-Karp, closure MILP, "
                           "local search then closure MILP; flow model for crossing limits"),
        SolverSpec(name="dp", factory=_ref(f"{SOLVERS}:DynamicProgrammingSolver"),
                   config=_ref(f"{SOLVERS}:DynamicProgrammingOptions"), exact=True,
                   applies_to=ONLY, supports=EXCLUSIONS,
                   summary="Held-Karp dynamic programming over subsets of mandatory nodes"),
        SolverSpec(name="bnb", factory=_ref(f"{SOLVERS}:BranchAndBoundSolver"),
                   config=_ref(f"{SOLVERS}:BranchAndBoundOptions"), exact=True,
                   applies_to=ONLY, supports=EXCLUSIONS, uses=("bound", "heuristics"),
                   summary="depth-first branch and bound on the mandatory search tree"),
        SolverSpec(name="astar", factory=_ref(f"{SOLVERS}:AStarSolver"),
                   config=_ref(f"{SOLVERS}:AStarOptions"), exact=True, applies_to=ONLY,
                   supports=EXCLUSIONS,
                   summary="A* on the planning domain of Table 3.4 with the MST heuristic"),
        # the same A* with a learned h ([[heuristics]] gcn_value, §4.2): not exact.
        SolverSpec(name="astar_guided", factory=_ref(f"{SOLVERS}:AStarSolver"),
                   config=_ref(f"{SOLVERS}:AStarOptions"), exact=False, applies_to=ONLY,
                   supports=EXCLUSIONS,
                   uses=("heuristics",),
                   summary="A* on the planning domain with a learned value as h (feasible)"),
        SolverSpec(name="flow", factory=_ref(f"{MILP_SOLVERS}:FlowModelSolver"),
                   config=_ref(f"{MILP_SOLVERS}:FlowOptions"), exact=True, applies_to=ONLY,
                   supports=ROUTE_FEATURES,
                   uses=("backend", "heuristics"), backend_capabilities=("milp",),
                   default_backend="highs",
                   summary="flow model on the graph (integer flows, connectivity) on a MILP"),
        SolverSpec(name="local", factory=_ref(f"{LOCAL_SOLVER}:LocalSolver"),
                   config=_ref(f"{LOCAL_SOLVER}:LocalSolverOptions"), exact=False,
                   applies_to=ONLY, supports=EXCLUSIONS, uses=("backend", "heuristics"),
                   backend_capabilities=("milp", "lp_duals"), default_backend="highs",
                   summary="local search from a start order, with a certified gap (§4.3)"),
        SolverSpec(name="closure_milp", factory=_ref(f"{MILP_SOLVERS}:ClosureMilpSolver"),
                   config=NoOptions, exact=True,
                   applies_to=ONLY, supports=EXCLUSIONS, uses=("backend", "heuristics"),
                   backend_capabilities=("milp", "lp_duals"), default_backend="highs",
                   summary="subtour-cut MILP on the metric closure of the terminals"),
    ]


@hookimpl
def maneuver_register_bounds() -> Iterable[BoundSpec]:
    """Admissible remaining-cost bounds for the mandatory search tree."""
    return [
        BoundSpec(name="zeta", factory=_ref("components.bounds:ZetaBound"), applies_to=ONLY,
                  summary="Eq. 3.11: half the two cheapest links of each remaining node"),
        BoundSpec(name="mst", factory=_ref("components.bounds:MinimumSpanningTreeBound"),
                  applies_to=ONLY,
                  summary="MST of the remaining nodes plus cheapest links in and out"),
    ]


LEARNED = "components.learned"
#: The model architectures the learned components accept (learning/networks.py).
GCN_ARCHITECTURES = ("gcn-itinerary", "gcn-itinerary-agnostic")


@hookimpl
def maneuver_register_heuristics() -> Iterable[HeuristicSpec]:
    """Initial incumbents (upper bounds)."""
    # what both GCN heuristics take: a GCN model of either architecture, and torch
    guided = {"config": _ref(f"{LEARNED}:GcnOptions"), "applies_to": ONLY, "uses_model": True,
              "model_architectures": GCN_ARCHITECTURES, **NEEDS_TORCH}
    return [
        HeuristicSpec(name="nearest_neighbour_two_opt",
                      factory=_ref("components.heuristics:NearestNeighbourTwoOpt"),
                      config=_ref("components.heuristics:LocalSearchOptions"), applies_to=ONLY,
                      summary="nearest neighbour order improved by 2-opt and or-opt"),
        HeuristicSpec(name="random_order", factory=_ref(f"{LOCAL}:RandomOrder"),
                      config=_ref(f"{LOCAL}:RandomOrderOptions"), applies_to=ONLY,
                      summary="a shuffled order (start of the local search, Table 4.2)"),
        HeuristicSpec(name="nearest_neighbour", factory=_ref(f"{LOCAL}:NearestNeighbour"),
                      config=NoOptions, applies_to=ONLY,
                      summary="the nearest-neighbour order, not improved"),
        HeuristicSpec(name="local_search", factory=_ref(f"{LOCAL}:IteratedLocalSearch"),
                      config=_ref(f"{LOCAL}:IteratedLocalSearchOptions"), applies_to=ONLY,
                      summary="improver: 2-opt, or-opt and double-bridge kicks (§4.3)"),
        HeuristicSpec(name="fast_tsp", factory=_ref(f"{LOCAL}:FastTsp"),
                      config=_ref(f"{LOCAL}:FastTspOptions"), applies_to=ONLY,
                      requires=("fast_tsp",), extra="fast",
                      summary="improver: the compiled local search of fast-tsp "
                              "(symmetric costs)"),
        HeuristicSpec(name="gcn_order", factory=_ref(f"{LEARNED}:GcnOrder"), **guided,
                      summary="the GCN's recursive order of the mandatory nodes (§3.3.4)"),
        HeuristicSpec(name="gcn_value", factory=_ref(f"{LEARNED}:GcnValue"), **guided,
                      summary="the GCN value head as A*'s h (§4.2; not admissible)"),
    ]


MODELS = "learning.networks"
#: The option class of every model component (checkpoint, device, strict).
MODEL_OPTIONS = lazy("maneuver.plugins.learning.models:ModelOptions")


@hookimpl
def maneuver_register_models() -> Iterable[ModelSpec]:
    """The GCNs of thesis §3.2-3.3 and §4.2 (extra ``learn``): one per graph, and the
    graph-agnostic one (§7.2, future work 2) the GCN stacks ship with."""
    return [
        ModelSpec(name="gcn_itinerary", factory=_ref(f"{MODELS}:load_per_graph_model"),
                  config=MODEL_OPTIONS, applies_to=ONLY, **NEEDS_TORCH,
                  architecture="gcn-itinerary",
                  summary="GCN trained for one graph (thesis §3.2-3.3, §4.2)"),
        ModelSpec(name="gcn_itinerary_agnostic",
                  factory=_ref(f"{MODELS}:load_agnostic_model"), config=MODEL_OPTIONS,
                  applies_to=ONLY, **NEEDS_TORCH,
                  architecture="gcn-itinerary-agnostic",
                  summary="graph-agnostic GCN: one model for any graph (§7.2)"),
    ]


@hookimpl
def maneuver_register_trainers() -> Iterable[TrainerSpec]:
    """``maneuver train itinerary``: self-supervised data (§3.2.3, §3.3.3, §4.2.1) and
    GCN training."""
    return [TrainerSpec.from_module(PROBLEM, f"{PACKAGE}.experiments.trainer_cli",
                                    **NEEDS_TORCH,
                                    summary="train a GCN guide for the itinerary solvers "
                                            "(thesis §3.2-3.3, §4.2)")]


@hookimpl
def maneuver_register_benchmarks() -> Iterable[BenchmarkSpec]:
    """``maneuver bench itinerary``: thesis Table 3.5 and the large-|M| scaling table;
    ``maneuver bench local-search``: thesis Table 4.2 layout (§4.3.3)."""
    experiments = f"{PACKAGE}.experiments"
    return [BenchmarkSpec.from_module(PROBLEM, f"{experiments}.bench",
                                      summary="exact solvers: thesis Table 3.5 layout and "
                                              "scaling"),
            BenchmarkSpec.from_module("local-search", f"{experiments}.local_search_bench",
                                      summary="local search at hundreds of mandatory nodes: "
                                              "thesis Table 4.2 layout, LKH-3 and OR-Tools "
                                              "beside"),
            BenchmarkSpec.from_module("serve", f"{experiments}.load_bench",
                                      requires=("fastapi", "uvicorn", "httpx"), extra="serve",
                                      summary="the HTTP service under concurrent clients: "
                                              "latency percentiles, errors, answers equal to "
                                              "the CLI's")]
