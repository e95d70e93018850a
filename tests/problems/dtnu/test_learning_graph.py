"""DTNU -> graph (thesis §6.2.4, Figure 6.5), the ``mpnn-dtnu`` model's checkpoints and
inference, and the MPNN child order of MPNN-TS-X (§6.2.6).

The graph tests need numpy only; the model tests skip without torch (the ``learn``
extra).
"""

from __future__ import annotations

import types
from collections import Counter
from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

import maneuver
from maneuver.budget import Budget
from maneuver.errors import ModelError
from maneuver.problems.dtnu.formats.io import read_dtnu
from maneuver.problems.dtnu.generators import GeneratorConfig, generate_dtnus
from maneuver.problems.dtnu.learning import graph_encoding as ge
from maneuver.problems.dtnu.learning.specs import child_order_specs, model_specs
from maneuver.problems.dtnu.model import DTNU, Conjunct, Constraint, ContingencyLink
from maneuver.problems.dtnu.solvers.ordering import Action, DecisionView, order_progress_first
from maneuver.problems.dtnu.solvers.rtdc import solve_rtdc
from maneuver.problems.dtnu.solvers.state import CompiledDtnu, compile_dtnu
from maneuver.specs import ChildOrderSpec
from maneuver.testing import needs_extra, plugin_host_for_tests

EXAMPLES = Path(maneuver.problems.dtnu.__file__).parent / "examples"
STACKS = Path(maneuver.problems.dtnu.__file__).parent / "stacks"
F = Fraction
CLASSES = slice(0, ge.N_CLASSES)
EDGE = {name: i for i, name in enumerate(ge.EDGE_FEATURES)}
NODE = {name: i for i, name in enumerate(ge.NODE_FEATURES)}


def edges_of(graph: ge.GraphArrays) -> list[tuple[int, int, int, bool, bool, str, bool]]:
    """(source, target, class, lower, negative, kind, through) of every edge."""
    rows = []
    for e in range(graph.n_edges):
        feats = graph.edge_features[e]
        assert feats[CLASSES].sum() == 1
        kind = "constraint" if feats[EDGE["constraint"]] else "contingency_link"
        assert feats[EDGE["constraint"]] + feats[EDGE["contingency_link"]] == 1
        rows.append((int(graph.edge_index[0, e]), int(graph.edge_index[1, e]),
                     int(np.argmax(feats[CLASSES])), bool(feats[EDGE["lower_bound"]]),
                     bool(feats[EDGE["negative"]]), kind, bool(feats[EDGE["disjunction"]])))
    return rows


# -- Figure 6.5 ----------------------------------------------------------------------

def test_figure_6_5_normalized_dtnu_is_the_thesis_gamma_prime():
    dtnu = read_dtnu(EXAMPLES / "thesis-figure-6-5-gamma.json")
    compiled = compile_dtnu(dtnu)
    groups = ge.normalized_groups(compiled, ge.root_state(compiled))
    third = 1 / 3
    # a2 - u1 in [0, 0.33]; a2 in [0, 0.33] or [0.5, 1]; L = {a1, [0, 0.66], u1}
    # (in the encoding's order: constraints sorted by their compiled conjuncts, links)
    assert groups == [
        ("constraint", (("a2", None, 0.0, pytest.approx(third)), ("a2", None, 0.5, 1.0))),
        ("constraint", (("a2", "u1", 0.0, pytest.approx(third)),)),
        ("contingency_link", (("u1", "a1", 0.0, pytest.approx(2 * third)),)),
    ]


def test_figure_6_5_graph_counts_and_edges_by_hand():
    graph = ge.encode_dtnu(read_dtnu(EXAMPLES / "thesis-figure-6-5-gamma.json"))
    # nodes: a1, a2 (controllable), u1 (uncontrollable), WAIT, one disjunction node
    a1, a2, u1, wait, d = range(5)
    assert graph.n_nodes == 5
    assert graph.node_features.shape == (5, ge.NODE_FEATURE_COUNT)
    assert graph.node_features.dtype == np.float32 and graph.edge_index.dtype == np.int64
    assert [int(np.argmax(row)) for row in graph.node_features] == [
        NODE["controllable"], NODE["controllable"], NODE["uncontrollable"], NODE["wait"],
        NODE["constraint_disjunction"]]
    assert graph.active.tolist() == [True, True, False, True, False]
    assert graph.active_names == ["a1", "a2", None]
    # a2 - u1 in [0, 1]: 2 direct edges; a2 in [0, 1] v a2 in [1.5, 3]: 2 conjuncts x 2
    # bounds x 2 edges through D; the link u1 - a1 in [0, 2]: 2 direct edges
    assert graph.n_edges == 12
    assert Counter(edges_of(graph)) == Counter([
        (u1, a2, 3, False, False, "constraint", False),    # a2 <= u1 + 1/3
        (a2, u1, 0, True, False, "constraint", False),     # u1 <= a2 - 0
        # a2 in [0, 1/3]: now -> D -> a2 (upper), a2 -> D -> now (lower)
        (wait, d, 3, False, False, "constraint", True),
        (d, a2, 3, False, False, "constraint", True),
        (a2, d, 0, True, False, "constraint", True), (d, wait, 0, True, False, "constraint", True),
        # a2 in [0.5, 1]
        (wait, d, 9, False, False, "constraint", True),
        (d, a2, 9, False, False, "constraint", True),
        (a2, d, 5, True, False, "constraint", True), (d, wait, 5, True, False, "constraint", True),
        (a1, u1, 6, False, False, "contingency_link", False),
        (u1, a1, 0, True, False, "contingency_link", False),
    ])


def test_distance_classes_are_exact_on_the_boundaries():
    assert [ge.distance_class(v, 10) for v in (0, 1, 3, 7, 9, 10)] == [0, 1, 3, 7, 9, 9]
    assert ge.distance_class(-7, 10) == 7
    assert ge.distance_class(F(7, 10), 1) == 7  # not 6 as float rounding could give


def test_infinite_bounds_give_no_edge_and_an_always_true_conjunct_drops_its_constraint():
    inf = float("inf")
    dtnu = DTNU(("a", "b"), ("u",),
                (Constraint((Conjunct("b", "a", F(2), inf),)),
                 Constraint((Conjunct("a", None, -inf, inf), Conjunct("b", None, F(1), F(4))))),
                (ContingencyLink("a", ((F(1), F(5)), (F(7), F(8))), "u"),))
    graph = ge.encode_dtnu(dtnu)
    rows = edges_of(graph)
    a, b, link = 0, 1, 4  # then u, WAIT
    assert graph.n_nodes == 5 and graph.node_features[link, NODE["link_disjunction"]] == 1
    constraint_edges = [r for r in rows if r[5] == "constraint"]
    assert constraint_edges == [(b, a, 2, True, False, "constraint", False)]  # lower only
    assert len([r for r in rows if r[5] == "contingency_link"]) == 8  # 2 intervals via L


def test_the_encoding_is_deterministic_and_keyed_by_content():
    dtnu = read_dtnu(EXAMPLES / "cimatti-figure-6-2.json")
    first, second = ge.encode_dtnu(dtnu), ge.encode_dtnu(dtnu)
    for name in ("node_features", "edge_index", "edge_features", "active"):
        np.testing.assert_array_equal(getattr(first, name), getattr(second, name))
    assert first.key() == second.key()
    assert first.key() != ge.encode_dtnu(read_dtnu(
        EXAMPLES / "thesis-figure-6-5-gamma.json")).key()


# -- views in the middle of a search -------------------------------------------------

class RecordingOrder:
    """Progress-first order that keeps every view it is shown."""

    def __init__(self) -> None:
        self.views: list[DecisionView] = []

    def prepare(self, compiled: CompiledDtnu):
        def order(view: DecisionView) -> Sequence[Action]:
            self.views.append(view)
            return order_progress_first(view)
        return order


def recorded_views(dtnu: DTNU) -> list[DecisionView]:
    from maneuver.plugins.backends.temporal.dispatch import solve_dtn

    recorder = RecordingOrder()
    solve_rtdc(dtnu, Budget(time_limit=20).start(), leaf_solver=solve_dtn,
               child_order=recorder, strong_check=False, memoize=False)
    return recorder.views


def test_every_view_of_a_search_encodes_with_its_unexecuted_controllables_and_wait():
    views = recorded_views(read_dtnu(EXAMPLES / "cimatti-figure-6-2.json"))
    assert len(views) > 5
    times = set()
    for view in views:
        graph = ge.encode_view(view)
        state, names = view.state, view.compiled.names
        controllables = sorted(state.unscheduled)
        assert graph.active_names == [names[a] for a in controllables] + [None]
        assert graph.active.sum() == len(controllables) + 1
        timepoints = len(controllables) + len(state.waiting)
        assert graph.node_features[:timepoints, NODE["controllable"]].sum() == len(controllables)
        assert graph.node_features[timepoints, NODE["wait"]] == 1
        assert graph.active[timepoints] and not graph.active[timepoints + 1:].any()
        if graph.n_edges:
            assert graph.edge_index.min() >= 0 and graph.edge_index.max() < graph.n_nodes
        np.testing.assert_array_equal(graph.edge_features[:, CLASSES].sum(axis=1), 1)
        scheduled = {a for a in range(view.compiled.n_controllables)} - state.unscheduled
        assert all(names[a] not in graph.active_names for a in scheduled)
        times.add(view.time)
    assert len(times) > 1  # views after waits were encoded, with relative times


def test_an_activated_uncontrollable_is_marked_and_tied_to_now():
    views = recorded_views(read_dtnu(EXAMPLES / "cimatti-figure-6-2.json"))
    activated = [v for v in views if v.state.activated]
    assert activated
    view = activated[0]
    graph = ge.encode_view(view)
    u_row = len(view.state.unscheduled)  # first uncontrollable
    wait_row = u_row + len(view.state.waiting)
    assert graph.node_features[u_row, NODE["activated"]] == 1
    link = [r for r in edges_of(graph) if r[5] == "contingency_link"]
    assert link and all(wait_row in (r[0], r[1]) or r[6] for r in link)


# -- the model ---------------------------------------------------------------------

@pytest.fixture
def torch_one_thread():
    torch = needs_extra("torch", "learn")
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield torch
    torch.set_num_threads(before)


@pytest.fixture
def checkpoint(tmp_path, torch_one_thread):
    from maneuver.problems.dtnu.learning import networks as models
    torch_one_thread.manual_seed(0)
    hyperparameters = models.default_hyperparameters(width=8, layers=3, edge_hidden=16)
    module = models.build_dtnu_mpnn(**hyperparameters)
    path = models.save_dtnu_checkpoint(tmp_path / "mpnn.pt", module, hyperparameters,
                                       {"instances": 0, "note": "random weights"})
    return path, module


def test_checkpoint_round_trip_gives_the_same_probabilities(checkpoint):
    from maneuver.plugins.learning.models import ModelOptions
    from maneuver.problems.dtnu.learning import networks as models
    path, module = checkpoint
    loaded = models.load_dtnu_model(ModelOptions(checkpoint=str(path)))
    assert loaded.architecture == "mpnn-dtnu" and loaded.problem == "dtnu"
    graphs = [ge.encode_dtnu(read_dtnu(EXAMPLES / "cimatti-figure-6-2.json")),
              ge.encode_dtnu(read_dtnu(EXAMPLES / "thesis-figure-6-5-gamma.json"))]
    batched = models.probabilities(loaded, graphs)
    alone = [models.probabilities(module, [g])[0] for g in graphs]
    for graph, joint, single in zip(graphs, batched, alone, strict=True):
        assert joint.shape == (len(graph.active_names),)
        assert ((joint > 0) & (joint < 1)).all()
        np.testing.assert_allclose(joint, single, rtol=1e-5)


def test_a_checkpoint_of_another_architecture_is_refused(tmp_path, torch_one_thread):
    from maneuver.plugins.learning.checkpoints import CheckpointMetadata, save_checkpoint
    from maneuver.plugins.learning.models import ModelOptions
    from maneuver.problems.dtnu.learning import networks as models
    other = save_checkpoint(tmp_path / "gcn.pt", {"w": torch_one_thread.zeros(1)},
                            CheckpointMetadata(architecture="gcn-itinerary-agnostic",
                                               problem="itinerary"))
    with pytest.raises(ModelError, match="architecture 'gcn-itinerary-agnostic'") as info:
        models.load_dtnu_model(ModelOptions(checkpoint=str(other)))
    assert str(other) in str(info.value) and "metadata.architecture" in str(info.value)
    # right architecture, but written for another encoding width
    hyperparameters = models.default_hyperparameters(edge_in=ge.EDGE_FEATURE_COUNT + 1)
    # (as many weights as a real network, so that only the width is at fault)
    wide = save_checkpoint(tmp_path / "wide.pt", {"w": torch_one_thread.zeros(50_000)},
                           CheckpointMetadata(architecture="mpnn-dtnu", problem="dtnu",
                                              hyperparameters=hyperparameters))
    with pytest.raises(ModelError, match="edge features") as info:
        models.load_dtnu_model(ModelOptions(checkpoint=str(wide)))
    assert str(wide) in str(info.value)


# -- the child order ---------------------------------------------------------------

def learning_plugin() -> types.ModuleType:
    """Registers the specs of ``specs.py`` (as the DTNU plugin does once wired)."""
    module = types.ModuleType("dtnu_learning_probe")
    module.maneuver_register_models = maneuver.hookimpl(
        model_specs, specname="maneuver_register_models")
    module.maneuver_register_child_orders = maneuver.hookimpl(
        child_order_specs, specname="maneuver_register_child_orders")
    return module


def host_with_mpnn_order():
    host = plugin_host_for_tests()
    if "mpnn_order" in host.registry.names(ChildOrderSpec.kind, "dtnu"):
        return host
    return plugin_host_for_tests(extra_plugins=[("dtnu_learning_probe", learning_plugin())])


def small_dtnus(count: int) -> list[DTNU]:
    config = GeneratorConfig(controllables=(3, 5), uncontrollables=(1, 2), disjuncts=(1, 3),
                             link_intervals=(1, 2), bounds=(0, 30))
    return generate_dtnus(count, seed=11, config=config, name_prefix="small")


def test_the_mpnn_order_returns_permutations_and_stops_at_max_depth(checkpoint):
    from maneuver.plugins.learning.models import ModelOptions
    from maneuver.problems.dtnu.learning import networks as models
    from maneuver.problems.dtnu.learning.mpnn_order import MpnnOrderOptions, mpnn_order

    loaded = models.load_dtnu_model(ModelOptions(checkpoint=str(checkpoint[0])))
    dtnu = read_dtnu(EXAMPLES / "cimatti-figure-6-2.json")
    views = recorded_views(dtnu)
    component = mpnn_order(MpnnOrderOptions(max_depth=2), loaded)
    order = component.prepare(views[0].compiled)
    for view in views:
        ordered = list(order(view))
        assert Counter(id(a) for a in ordered) == Counter(id(a) for a in view.actions)
    stats = component.last.stats()
    assert 0 < stats["mpnn_guided_nodes"] < len(views)
    assert stats["mpnn_deepest_guided"] <= 2
    assert stats["mpnn_forward_passes"] + stats["mpnn_cache_hits"] == stats["mpnn_guided_nodes"]
    # the root is guided: its order is by decreasing probability
    root = component.prepare(views[0].compiled)
    first = list(root(views[0]))
    graph, values = root.predict(views[0])
    probability = dict(zip(graph.active_names, values.tolist(), strict=True))
    ranked = [probability[None if a.kind == "wait" else a.timepoint] for a in first]
    assert ranked == sorted(ranked, reverse=True)
    with pytest.raises(ValueError, match="max_depth"):
        MpnnOrderOptions(max_depth=-1)


def test_mpnn_ts_verdicts_equal_those_of_ts_on_small_generated_dtnus(checkpoint, tmp_path):
    """``dtnu/ts`` as shipped, and the same stack with ``mpnn_order``; the strong check
    settles most small DTNUs before any search, so both are also compared with it
    off, where every instance goes through the tree search and its child order."""
    from maneuver.stack import load_stack

    host = host_with_mpnn_order()
    text = (STACKS / "ts.toml").read_text()
    assert 'name = "progress_first"' in text and 'name = "rtdc"' in text
    guided = text.replace('name = "progress_first"', 'name = "mpnn_order"\nmax_depth = 15')
    guided += f'\n[model]\nname = "mpnn_dtnu"\ncheckpoint = "{checkpoint[0].as_posix()}"\n'
    searched = {}
    for stem, body in (("mpnn-ts", guided), ("ts-search", text), ("mpnn-ts-search", guided)):
        if stem.endswith("-search"):
            body = body.replace('name = "rtdc"', 'name = "rtdc"\nstrong_check = false')
        (tmp_path / f"{stem}.toml").write_text(body)
        searched[stem] = load_stack(tmp_path / f"{stem}.toml", host=host)
    ts = load_stack("dtnu/ts", host=host)
    compared = guided_nodes = 0
    for dtnu in small_dtnus(20):
        verdicts = {name: str(stack.solve(dtnu, Budget(time_limit=10)).status)
                    for name, stack in (("ts", ts), *searched.items())}
        order = searched["mpnn-ts-search"].components.child_order
        assert order.last is not None  # the search ran and prepared the order
        guided_nodes += order.last.stats()["mpnn_guided_nodes"]
        if "unknown" in verdicts.values():
            continue
        assert len(set(verdicts.values())) == 1, (dtnu.name, verdicts)
        compared += 1
    assert compared >= 15
    assert guided_nodes >= 20  # the order guided nodes of many instances
