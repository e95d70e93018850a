"""GCN-guided itinerary components (thesis §3.3.4, §3.2.4, §4.2): ``gcn_order`` as B&B's
initial upper bound and child ranking, the flow model's probing, ``gcn_value`` as A*'s h.

Guidance must never change a proven answer: with tiny untrained models (only the
plumbing is under test) the guided stacks return the optimum of the plain ones and
of brute force.  The learned A* is feasible, never optimal.  Models are built here
in a temporary folder and named by test stack files.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from maneuver.budget import Budget
from maneuver.errors import ConfigError, ManeuverError, ModelError
from maneuver.plugins.backends.highs import HighsBackend
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.paths.prepared import prepare
from maneuver.problems.itinerary.paths.reduction import expand_order
from maneuver.problems.itinerary.paths.terminals import order_cost
from maneuver.problems.itinerary.solvers.astar import astar_planning_domain
from maneuver.problems.itinerary.solvers.branch_and_bound import (
    MandatoryOrderTree,
    solve_branch_and_bound,
)
from maneuver.problems.itinerary.solvers.brute_force import brute_force_order
from maneuver.problems.itinerary.solvers.flow import objective_scale, solve_flow_model
from maneuver.result import Status
from maneuver.stack import load_stack, resolve_stack
from maneuver.testing import assert_same_optimum, needs_extra

# -- models and stacks written to a temporary folder -----------------------------------


@pytest.fixture(scope="module")
def torch():
    module = needs_extra("torch", "learn")
    threads = module.get_num_threads()
    module.set_num_threads(1)  # tiny networks: more threads only contend
    yield module
    module.set_num_threads(threads)


@pytest.fixture(scope="module")
def models(torch, tmp_path_factory) -> dict[str, Path]:
    """Tiny untrained checkpoints: agnostic node head, agnostic value head, and a
    per-graph node head for :func:`home_graph`."""
    from maneuver.problems.itinerary.learning.networks import (
        AGNOSTIC,
        PER_GRAPH,
        build_itinerary_gcn,
        default_hyperparameters,
        save_itinerary_checkpoint,
    )

    folder = tmp_path_factory.mktemp("models")
    paths = {}
    torch.manual_seed(0)
    for name, architecture, head, graph in (
            ("node", AGNOSTIC, "node", None), ("value", AGNOSTIC, "value", None),
            ("per_graph", PER_GRAPH, "node", home_graph())):
        hyper = default_hyperparameters(architecture, graph, head=head, width=8, depth=2)
        module = build_itinerary_gcn(**hyper)
        paths[name] = save_itinerary_checkpoint(
            folder / f"{name}.pt", module, hyper, architecture,
            graph.fingerprint() if graph is not None else None, {"note": "untrained"})
    return paths


def home_graph():
    return generators.terrain_graph(12, seed=5)


def write_stack(folder: Path, name: str, body: str, checkpoint: Path,
                model: str = "gcn_itinerary_agnostic") -> Path:
    path = folder / f"{name}.toml"
    path.write_text(f'problem = "itinerary"\n{body}\n[model]\nname = "{model}"\n'
                    f'checkpoint = "{checkpoint.as_posix()}"\n', encoding="utf-8")
    return path


BNB = '[solver]\nname = "bnb"\nchildren = "{children}"\n[bound]\nname = "zeta"\n' \
      '[[heuristics]]\nname = "gcn_order"\n'
FLOW = '[solver]\nname = "flow"\nprobing = "{probing}"\n[[heuristics]]\nname = "gcn_order"\n'
ASTAR = '[solver]\nname = "astar_guided"\n[[heuristics]]\nname = "gcn_value"\n'


@pytest.fixture(scope="module")
def guided(models, tmp_path_factory, pm) -> dict:
    folder = tmp_path_factory.mktemp("stacks")
    files = {
        "bnb+gcn": write_stack(folder, "b", BNB.format(children="nearest"), models["node"]),
        "bnb+gcn ranked": write_stack(folder, "br", BNB.format(children="heuristic"),
                                      models["node"]),
        "flow incumbent": write_stack(folder, "fi", FLOW.format(probing="incumbent"),
                                      models["node"]),
        "flow first_node": write_stack(folder, "ff", FLOW.format(probing="first_node"),
                                       models["node"]),
    }
    return {name: load_stack(path, host=pm) for name, path in files.items()}


def random_missions(count: int, seed: int) -> list[Mission]:
    """|M| 3..7 on undirected and directed random graphs and terrains."""
    rng = np.random.default_rng(seed)
    missions = []
    for number in range(count):
        n = int(rng.integers(9, 16))
        graph_seed = int(rng.integers(1 << 30))
        if number % 3 == 0:
            graph = generators.random_connected_graph(n, 0.2, seed=graph_seed)
        elif number % 3 == 1:
            graph = generators.random_connected_graph(n, 0.25, seed=graph_seed, directed=True)
        else:
            graph = generators.terrain_graph(n, seed=graph_seed)
        k = int(rng.integers(3, 8))
        missions.append(generators.uniform_instances(graph, 1, k,
                                                     seed=int(rng.integers(1 << 30)))[0])
    return missions


def check_walk(mission: Mission, path_ids: list, objective: float) -> None:
    """A real walk start..dest through every mandatory node, costing ``objective``."""
    graph = mission.graph
    assert path_ids[0] == mission.start and path_ids[-1] == mission.dest
    assert set(mission.mandatory) <= set(path_ids)
    weights: dict[tuple[int, int], float] = {}
    for t, h, w in zip(graph.arc_tails, graph.arc_heads, graph.arc_weights, strict=True):
        key = (int(t), int(h))
        weights[key] = min(weights.get(key, math.inf), float(w))
    index = graph.index
    total = sum(weights[(index[a], index[b])] for a, b in itertools.pairwise(path_ids))
    assert total == pytest.approx(objective, rel=1e-9, abs=1e-9)


# -- guidance keeps the optimum --------------------------------------------------------


def test_guided_stacks_return_the_plain_optimum_and_brute_force(guided, pm):
    plain = {"bnb": load_stack("itinerary/bnb", host=pm),
             "flow": load_stack("itinerary/flow", host=pm)}
    for mission in random_missions(30, seed=11):
        prepared = prepare(mission)
        objectives = {"brute_force": brute_force_order(prepared.costs).cost}
        for name, stack in {**plain, **guided}.items():
            result = stack.solve(mission, Budget(time_limit=60))
            assert result.status is Status.OPTIMAL, (name, result.message)
            check_walk(mission, result.solution["path"], result.objective)
            objectives[name] = result.objective
        assert_same_optimum(objectives, context=str(mission))


def test_gcn_order_is_the_initial_upper_bound_and_inference_is_timed(guided):
    mission = random_missions(1, seed=3)[0]
    result = guided["bnb+gcn"].solve(mission)
    assert result.stats["inference_seconds"] >= 0
    assert result.stats["initial_upper_bound"] >= result.objective - 1e-9


def test_gcn_order_proposes_terminal_indices(models, pm):
    from maneuver.plugins.learning import ModelOptions
    from maneuver.problems.itinerary.components.learned import GcnOptions, GcnOrder
    from maneuver.problems.itinerary.learning.networks import GuidedOrder, load_agnostic_model

    model = load_agnostic_model(ModelOptions(checkpoint=str(models["node"])))
    mission = random_missions(1, seed=8)[0]
    prepared = prepare(mission)
    proposal = GcnOrder(GcnOptions(), model).prepare(prepared).propose(Budget().start())
    assert sorted(proposal.order) == list(range(1, prepared.k + 1))
    assert proposal.cost == pytest.approx(order_cost(prepared.costs, proposal.order))
    assert not proposal.proven_optimal
    assert set(expand_order(mission, prepared.paths, proposal.order)) >= set(
        mission.required_indices.tolist())
    assert proposal.stats["inference_complete"]
    terminal_of = {int(node): t for t, node in enumerate(prepared.terminals[1:-1], 1)}
    expected = tuple(terminal_of[int(node)] for node in GuidedOrder(model).order(mission))
    assert proposal.order == expected  # the model's recursive order, as terminals


class ExpiresAfter:
    """A deadline that expires after ``polls`` polls."""

    def __init__(self, polls: int) -> None:
        self.polls = polls

    def expired(self) -> bool:
        self.polls -= 1
        return self.polls < 0


def test_gcn_order_completes_nearest_first_when_the_deadline_passes(models):
    from maneuver.plugins.learning import ModelOptions
    from maneuver.problems.itinerary.components.learned import GcnOptions, GcnOrder
    from maneuver.problems.itinerary.learning.networks import load_agnostic_model

    model = load_agnostic_model(ModelOptions(checkpoint=str(models["node"])))
    mission = next(m for m in random_missions(10, seed=2) if m.k >= 5)
    prepared = prepare(mission)
    heuristic = GcnOrder(GcnOptions(), model)
    assert heuristic.prepare(prepared).propose(ExpiresAfter(0)) is None
    proposal = heuristic.prepare(prepared).propose(ExpiresAfter(2))  # one GCN step
    assert not proposal.stats["inference_complete"]
    assert sorted(proposal.order) == list(range(1, prepared.k + 1))
    rest = proposal.order[1:]
    for position in range(len(rest)):  # nearest neighbour from the GCN's first choice
        last = proposal.order[position]
        assert prepared.costs[last, rest[position]] == min(
            prepared.costs[last, t] for t in rest[position:])


# -- children ranked by the heuristic's order --------------------------------------------


def test_child_ranks_order_the_children_and_keep_the_optimum():
    rng = np.random.default_rng(4)
    points = rng.random((8, 2))
    costs = np.linalg.norm(points[:, None] - points[None], axis=2)
    tree = MandatoryOrderTree(costs, child_ranks=[5, 4, 3, 2, 1, 0])
    assert [kid[0] for kid in tree.children(tree.root())] == [6, 5, 4, 3, 2, 1]
    nearest = MandatoryOrderTree(costs)
    assert [kid[0] for kid in nearest.children(nearest.root())] == [
        int(t) + 1 for t in np.argsort(costs[0, 1:7], kind="stable")]
    deadline = Budget().start()
    ranked = solve_branch_and_bound(costs, deadline, child_ranks=[5, 4, 3, 2, 1, 0])
    plain = solve_branch_and_bound(costs, deadline)
    assert ranked.proven_optimal and ranked.stats["children"] == "ranked"
    assert ranked.cost == pytest.approx(plain.cost)
    assert ranked.cost == pytest.approx(brute_force_order(costs).cost)
    with pytest.raises(ValueError, match="one rank per mandatory terminal"):
        solve_branch_and_bound(costs, deadline, child_ranks=[0, 1])


def test_ranked_children_change_the_visit_order(guided):
    """Same optimum, and the search visits nodes differently on some mission."""
    differ = 0
    for mission in random_missions(12, seed=21):
        nearest = guided["bnb+gcn"].solve(mission)
        ranked = guided["bnb+gcn ranked"].solve(mission)
        assert ranked.stats["children"] == "ranked" and nearest.stats["children"] == "nearest"
        assert ranked.objective == pytest.approx(nearest.objective)
        differ += ranked.stats["nodes"] != nearest.stats["nodes"]
    assert differ > 0


# -- flow probing ----------------------------------------------------------------------------


def test_flow_with_any_incumbent_keeps_the_optimum():
    """An optimal incumbent is proven (cut off, nothing better); a poor one is beaten."""
    backend = HighsBackend()
    for mission in random_missions(8, seed=5):
        prepared = prepare(mission)
        graph = mission.graph
        best = brute_force_order(prepared.costs)
        worst = max(itertools.permutations(range(1, prepared.k + 1)),
                    key=lambda order: order_cost(prepared.costs, order))
        arguments = (graph.n, graph.arc_tails, graph.arc_heads, graph.arc_weights,
                     mission.start_index, mission.dest_index, mission.required_indices,
                     Budget(time_limit=60).start(), backend)
        for order in (best.order, worst):
            walk = expand_order(mission, prepared.paths, order)
            outcome = solve_flow_model(*arguments,
                                       incumbent=(walk, order_cost(prepared.costs, order)))
            assert outcome.proven_optimal
            assert outcome.cost == pytest.approx(best.cost, rel=1e-7)
        forced = solve_flow_model(*arguments, forced_first=int(graph.out_indices[
            graph.out_indptr[mission.start_index]]))
        assert forced.cost >= best.cost - 1e-6  # a restriction: never below the optimum


class CutOffBackend:
    """A MILP backend that proves nothing beats the cutoff (and records it)."""

    name = "cut_off"
    capabilities = ("milp",)

    def __init__(self) -> None:
        self.cutoffs: list[float | None] = []

    def new_model(self):
        from maneuver.plugins.backends.milp import MilpSolution, MilpStatus

        backend = self

        class Model:
            def add_variables(self, count, **_):
                return np.arange(count)

            def add_rows(self, *_):
                return np.zeros(0, dtype=np.int64)

            def solve(self, deadline=None, relax=False, *, gap=0.0, cutoff=None):
                backend.cutoffs.append(cutoff)
                return MilpSolution(MilpStatus.OBJECTIVE_BOUND, math.nan, math.inf, None, 0.0)

        return Model()


def test_a_cut_off_solve_proves_the_incumbent():
    mission = random_missions(1, seed=6)[0]
    prepared = prepare(mission)
    graph = mission.graph
    order = tuple(range(1, prepared.k + 1))
    walk = expand_order(mission, prepared.paths, order)
    cost = order_cost(prepared.costs, order)
    backend = CutOffBackend()
    outcome = solve_flow_model(graph.n, graph.arc_tails, graph.arc_heads, graph.arc_weights,
                               mission.start_index, mission.dest_index,
                               mission.required_indices, Budget().start(), backend,
                               incumbent=(walk, cost))
    # the MILP sees the objective scaled to a largest coefficient of 1 (objective_scale)
    scale = objective_scale(np.asarray(graph.arc_weights, dtype=np.float64))
    assert backend.cutoffs == pytest.approx([cost * scale], rel=1e-12)
    assert outcome.proven_optimal and outcome.path == walk and outcome.cost == cost
    assert outcome.stats["incumbent_proven"]


def test_first_node_probe_reports_its_probe(guided):
    mission = random_missions(1, seed=9)[0]
    result = guided["flow first_node"].solve(mission)
    assert result.stats["probing"] == "first_node"
    assert result.stats["probe_first_node"] in mission.graph.node_ids
    assert result.stats["initial_upper_bound"] >= result.objective - 1e-6


# -- A* with a learned h ---------------------------------------------------------------------


class CountingEstimator:
    """A fake value estimator: half the straight cost to dest, counting its calls."""

    def __init__(self, dist: np.ndarray, dest: int) -> None:
        self.dist, self.dest, self.calls, self.states = dist, dest, 0, 0

    def estimate(self, nodes, remaining):
        self.calls += 1
        self.states += len(nodes)
        assert remaining.shape == (len(nodes), remaining.shape[1]) and remaining.dtype == bool
        return 0.5 * self.dist[nodes, self.dest]


def test_astar_prices_the_successors_of_a_state_in_one_call():
    from maneuver.problems.itinerary.paths.shortest_paths import shortest_paths

    mission = random_missions(1, seed=13)[0]
    graph = mission.graph
    prepared = prepare(mission)
    estimator = CountingEstimator(shortest_paths(graph).dist, mission.dest_index)
    outcome = astar_planning_domain(
        graph.out_indptr, graph.out_indices, graph.out_weights, None, mission.start_index,
        mission.dest_index, mission.required_indices, Budget().start(),
        closure=prepared.costs, estimator=estimator)
    assert not outcome.proven_optimal and outcome.bound == -math.inf
    assert estimator.calls <= outcome.stats["states_expanded"] + 1
    assert estimator.states <= outcome.stats["states_generated"] + 1
    assert outcome.cost >= brute_force_order(prepared.costs).cost - 1e-9


def test_astar_gcn_is_feasible_never_optimal(models, tmp_path, pm):
    stack = load_stack(write_stack(tmp_path, "a", ASTAR, models["value"]), host=pm)
    for mission in random_missions(6, seed=17):
        result = stack.solve(mission, Budget(time_limit=60))
        assert result.status is Status.FEASIBLE, result.message
        assert "not admissible" in result.stats["note"]
        assert result.bound is None
        check_walk(mission, result.solution["path"], result.objective)
        assert result.objective >= brute_force_order(prepare(mission).costs).cost - 1e-9


# -- refusals --------------------------------------------------------------------------------


def test_per_graph_model_on_another_graph_is_refused_in_one_line(models, tmp_path, pm):
    stack = load_stack(write_stack(tmp_path, "p", BNB.format(children="nearest"),
                                   models["per_graph"], model="gcn_itinerary"), host=pm)
    home = home_graph()
    ids = home.node_ids
    assert stack.solve(Mission.create(home, ids[0], ids[3], [ids[5], ids[7]])).status \
        is Status.OPTIMAL
    other = generators.terrain_graph(12, seed=6)
    mission = generators.uniform_instances(other, 1, 3, seed=1)[0]
    with pytest.raises(ModelError) as caught:
        stack.solve(mission)
    message = str(caught.value)
    assert "\n" not in message
    assert "per_graph.pt" in message and "another graph" in message


def test_value_heuristic_refuses_a_node_head_and_order_a_value_head(models, tmp_path, pm):
    with pytest.raises(ModelError, match="value head"):
        load_stack(write_stack(tmp_path, "v", ASTAR, models["node"]), host=pm)
    with pytest.raises(ModelError, match="node head"):
        load_stack(write_stack(tmp_path, "o", BNB.format(children="nearest"),
                               models["value"]), host=pm)


def test_options_that_need_a_heuristic_are_refused_without_one(tmp_path, pm):
    cases = {
        "b": '[solver]\nname = "bnb"\nchildren = "heuristic"\n',
        "f": '[solver]\nname = "flow"\nprobing = "incumbent"\n',
        "t": '[solver]\nname = "flow"\nprobing = "first_node"\nformulation = "thesis"\n',
    }
    for name, body in cases.items():
        path = tmp_path / f"{name}.toml"
        path.write_text(f'problem = "itinerary"\n{body}', encoding="utf-8")
        with pytest.raises(ManeuverError):
            load_stack(path, host=pm).solve(random_missions(1, seed=1)[0])


def test_exact_astar_takes_no_heuristics(tmp_path, pm):
    path = tmp_path / "a.toml"
    path.write_text('problem = "itinerary"\n[solver]\nname = "astar"\n'
                    '[[heuristics]]\nname = "nearest_neighbour_two_opt"\n', encoding="utf-8")
    with pytest.raises(ConfigError, match="takes no heuristics"):
        load_stack(path, host=pm)
    path.write_text('problem = "itinerary"\n[solver]\nname = "astar_guided"\n'
                    '[[heuristics]]\nname = "nearest_neighbour_two_opt"\n', encoding="utf-8")
    with pytest.raises(ConfigError, match="value estimator"):
        load_stack(path, host=pm)


@pytest.mark.parametrize("name, solver, heuristic, checkpoint", [
    ("itinerary/bnb-gcn", "bnb", "gcn_order", "gcn-agnostic.pt"),
    ("itinerary/flow-gcn", "flow", "gcn_order", "gcn-agnostic.pt"),
    ("itinerary/astar-gcn", "astar_guided", "gcn_value", "gcn-agnostic-value.pt"),
])
def test_shipped_gcn_stacks_name_the_shipped_agnostic_checkpoints(pm, name, solver, heuristic,
                                                                  checkpoint):
    config = resolve_stack(name, pm)
    assert config.solver.name == solver
    assert [choice.name for choice in config.choices["heuristics"]] == [heuristic]
    model = config.one("model")
    assert model.name == "gcn_itinerary_agnostic"
    assert model.options["checkpoint"] == (
        f"package:maneuver.problems.itinerary.learning/{checkpoint}")
