"""Itinerary GCN: encodings (Eq. 3.8), the recursive order (§3.3.2.2), checkpoints,
the value head (§4.2), and a tiny overfit check of the whole training path."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from maneuver.testing import needs_extra

torch = needs_extra("torch", "learn")

from maneuver.errors import ModelError  # noqa: E402
from maneuver.plugins.learning import ModelOptions, model_factory, training_summary  # noqa: E402
from maneuver.plugins.learning.checkpoints import CheckpointMetadata  # noqa: E402
from maneuver.plugins.learning.gcn import masked_log_softmax  # noqa: E402
from maneuver.plugins.learning.models import LoadedModel  # noqa: E402
from maneuver.problems.itinerary.generators import random_connected_graph  # noqa: E402
from maneuver.problems.itinerary.learning import encoding  # noqa: E402
from maneuver.problems.itinerary.learning.networks import (  # noqa: E402
    AGNOSTIC,
    PER_GRAPH,
    GuidedOrder,
    build_itinerary_gcn,
    default_hyperparameters,
    first_node_preferences,
    graph_adjacency,
    model_specs,
    predict_values,
    save_itinerary_checkpoint,
)
from maneuver.problems.itinerary.model import Graph, Mission  # noqa: E402
from maneuver.problems.itinerary.paths.shortest_paths import shortest_paths  # noqa: E402

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def graph_of(n: int, seed: int) -> Graph:
    return random_connected_graph(n, 0.3, seed=seed)


def scaled(graph: Graph, factor: float) -> Graph:
    return Graph.from_arrays(graph.node_ids, graph.edge_tails, graph.edge_heads,
                             graph.edge_weights * factor)


def order_cost(dist: np.ndarray, start: int, dest: int, order) -> float:
    walk = (start, *order, dest)
    return float(sum(dist[a, b] for a, b in itertools.pairwise(walk)))


def brute_force_order(dist: np.ndarray, start: int, dest: int,
                      required: list[int]) -> tuple[int, ...]:
    return min(itertools.permutations(required),
               key=lambda order: order_cost(dist, start, dest, order))


def loaded(module: torch.nn.Module, architecture: str, hyperparameters=None,
           fingerprint: str | None = None) -> LoadedModel:
    metadata = CheckpointMetadata(architecture=architecture, problem="itinerary",
                                  hyperparameters=hyperparameters or {},
                                  graph_fingerprint=fingerprint)
    return LoadedModel(module=module.eval(), metadata=metadata, location="test",
                       device=torch.device("cpu"))


def untrained(architecture: str, graph: Graph, head: str = "node", seed: int = 0,
              **overrides) -> tuple[LoadedModel, dict]:
    torch.manual_seed(seed)
    hyper = default_hyperparameters(architecture, graph, head=head, **overrides)
    fingerprint = graph.fingerprint() if architecture == PER_GRAPH else None
    return loaded(build_itinerary_gcn(**hyper), architecture, hyper, fingerprint), hyper


# -- encodings -------------------------------------------------------------------------

def test_thesis_encoding_of_figure_3_1():
    # Figure 3.1: seven nodes, I = (3, 1, [0, 6]); Eq. 3.8 lists (st, ed, my) per node
    mask = np.zeros(7, dtype=bool)
    mask[[0, 6]] = True
    x = encoding.thesis_features(7, 3, 1, mask)
    assert x.shape == (7, 3) and x.dtype == np.float32
    assert x.reshape(-1).tolist() == [0, 0, 1,  # node 0: mandatory
                                      0, 1, 0,  # node 1: destination
                                      0, 0, 0,
                                      1, 0, 0,  # node 3: start
                                      0, 0, 0,
                                      0, 0, 0,
                                      0, 0, 1]  # node 6: mandatory


def test_thesis_batch_equals_one_by_one_and_bad_shapes_are_refused():
    rng = np.random.default_rng(0)
    current, dest = rng.integers(0, 9, 6), rng.integers(0, 9, 6)
    mandatory = rng.random((6, 9)) < 0.3
    batch = encoding.thesis_features_batch(current, dest, mandatory)
    assert batch.shape == (6, 9, 3) and batch.dtype == np.float32
    for i in range(6):
        np.testing.assert_array_equal(batch[i], encoding.thesis_features(
            9, current[i], dest[i], mandatory[i]))
    with pytest.raises(ValueError, match="shape"):
        encoding.thesis_features(9, 0, 1, np.zeros(8, dtype=bool))
    with pytest.raises(ValueError, match="bool"):
        encoding.thesis_features_batch(current, dest, mandatory.astype(int))


def test_agnostic_features_are_bounded_and_unit_free():
    graph = graph_of(12, seed=3)
    dist = shortest_paths(graph).dist
    current, dest = np.array([0, 4, 7]), np.array([5, 4, 1])
    mandatory = np.zeros((3, 12), dtype=bool)
    mandatory[:, [2, 9]] = True
    x = encoding.agnostic_features_from_matrix(dist, current, dest, mandatory)
    assert x.shape == (3, 12, len(encoding.AGNOSTIC_FEATURES)) and x.dtype == np.float32
    np.testing.assert_array_equal(x[..., :3],
                                  encoding.thesis_features_batch(current, dest, mandatory))
    assert x[..., 3:].min() >= 0 and x[..., 3:].max() == pytest.approx(1.0)
    np.testing.assert_allclose(x[0, :, 3], dist[0] / max(dist[0].max(), dist[:, 5].max()),
                               rtol=1e-6)
    doubled = scaled(graph, 2.0)
    y = encoding.agnostic_features_from_matrix(shortest_paths(doubled).dist, current, dest,
                                               mandatory)
    np.testing.assert_allclose(x, y, rtol=1e-6)
    np.testing.assert_allclose(encoding.propagation_weights(doubled.arc_weights),
                               encoding.propagation_weights(graph.arc_weights))


def test_unreachable_nodes_and_the_dijkstra_rows(monkeypatch):
    graph = Graph.from_edges([0, 1, 2, 3], [(0, 1, 2.0), (1, 2, 1.0)], directed=True)
    small_from = encoding.distance_rows(graph, [0, 2])
    small_to = encoding.distance_rows(graph, [2], to_targets=True)
    monkeypatch.setattr(encoding, "ALL_PAIRS_MAX_NODES", 0)  # the big-graph path
    np.testing.assert_array_equal(encoding.distance_rows(graph, [0, 2]), small_from)
    np.testing.assert_array_equal(encoding.distance_rows(graph, [2], to_targets=True), small_to)
    x = encoding.agnostic_features(0, 2, np.zeros(4, dtype=bool), small_from[0], small_to[0])
    assert x[3, 3] == encoding.UNREACHABLE and x[3, 4] == encoding.UNREACHABLE
    np.testing.assert_allclose(x[:3, 3], [0.0, 2 / 3, 1.0])


# -- the recursive order ---------------------------------------------------------------

@pytest.mark.parametrize("architecture", [PER_GRAPH, AGNOSTIC])
def test_recursive_order_is_a_permutation_of_the_mandatory_nodes(architecture):
    graph = graph_of(15, seed=1)
    model, _ = untrained(architecture, graph, width=16)
    guide = GuidedOrder(model)
    rng = np.random.default_rng(2)
    starts, dests, mandatory = [], [], []
    for k in (0, 1, 2, 5, 8):
        nodes = rng.permutation(15)
        starts.append(int(nodes[0]))
        dests.append(int(nodes[1]))
        mandatory.append(nodes[2:2 + k])
    batched = guide.orders(graph, starts, dests, mandatory)
    for start, dest, nodes, order in zip(starts, dests, mandatory, batched, strict=True):
        assert sorted(order.tolist()) == sorted(nodes.tolist())
        mission = Mission.create(graph, start, dest, nodes.tolist())
        np.testing.assert_array_equal(guide.order(mission), order)  # batch of 1 agrees


class Oracle(torch.nn.Module):
    """Logits that put the brute-force optimal next mandatory node first, decoded
    from the thesis features (st, ed, my): what a perfectly trained GCN would do."""

    def __init__(self, dist: np.ndarray) -> None:
        super().__init__()
        self.dist = dist
        self.calls = 0

    def forward(self, features: torch.Tensor, adjacency: torch.Tensor) -> torch.Tensor:
        self.calls += 1
        x = features.numpy()
        logits = np.zeros(x.shape[:2], dtype=np.float32)
        for b in range(x.shape[0]):
            current, dest = int(x[b, :, 0].argmax()), int(x[b, :, 1].argmax())
            required = np.flatnonzero(x[b, :, 2] > 0.5).tolist()
            best = brute_force_order(self.dist, current, dest, required)
            logits[b, best[0]] = 10.0
        return torch.from_numpy(logits)


def test_recursive_order_with_an_oracle_equals_brute_force():
    graph = random_connected_graph(9, 0.4, seed=4, weight_range=(1, 1000))
    dist = shortest_paths(graph).dist
    oracle = Oracle(dist)
    guide = GuidedOrder(loaded(oracle, PER_GRAPH))
    rng = np.random.default_rng(7)
    compared = 0
    for _ in range(6):
        nodes = rng.permutation(9)
        start, dest, required = int(nodes[0]), int(nodes[1]), nodes[2:7].tolist()
        order = guide.order(Mission.create(graph, start, dest, required)).tolist()
        best = brute_force_order(dist, start, dest, required)
        # equal costs, not equal orders: a mandatory node on a shortest path between two
        # others ties two orders, and each step re-solves its own sub-instance
        assert sorted(order) == sorted(required)
        assert order_cost(dist, start, dest, order) == order_cost(dist, start, dest, best)
        compared += 1
    assert compared == 6 and oracle.calls == 6 * 4  # |M| - 1 passes per mission


# -- the other heads -------------------------------------------------------------------

@pytest.mark.parametrize("architecture", [PER_GRAPH, AGNOSTIC])
def test_first_node_preferences_cover_the_neighbours_of_start(architecture):
    graph = graph_of(10, seed=5)
    model, _ = untrained(architecture, graph, width=16)
    mission = Mission.create(graph, 0, 7, [3, 4])
    p = first_node_preferences(model, mission)
    neighbours = graph.neighbours(0)
    assert p.shape == (10,) and p.sum() == pytest.approx(1.0)
    assert (p[neighbours] > 0).all()
    assert (np.delete(p, neighbours) == 0).all()


def test_agnostic_values_scale_with_the_costs_and_need_a_value_head():
    graph = graph_of(10, seed=6)
    model, _ = untrained(AGNOSTIC, graph, head="value", width=16)
    mandatory = np.zeros((2, 10), dtype=bool)
    mandatory[:, [2, 5]] = True
    values = predict_values(model, graph, [0, 1], [9, 8], mandatory)
    doubled = predict_values(model, scaled(graph, 2.0), [0, 1], [9, 8], mandatory)
    assert values.shape == (2,)
    np.testing.assert_allclose(doubled, 2 * values, rtol=1e-5)
    node_model, _ = untrained(AGNOSTIC, graph, width=16)
    with pytest.raises(ModelError, match="no value head"):
        predict_values(node_model, graph, [0], [9], mandatory[:1])
    per_graph, _ = untrained(PER_GRAPH, graph, head="value", width=16)
    assert predict_values(per_graph, graph, [0, 1], [9, 8], mandatory).shape == (2,)


# -- checkpoints -----------------------------------------------------------------------

def outputs(model: LoadedModel, graph: Graph) -> np.ndarray:
    mandatory = np.zeros((3, graph.n), dtype=bool)
    mandatory[:, [1, 2]] = True
    return GuidedOrder(model).forward(graph, np.array([0, 3, 4]), np.array([5, 6, 0]),
                                      mandatory)[0].numpy()


def test_per_graph_checkpoint_round_trip_and_refusal_on_another_graph(tmp_path):
    graph, other = graph_of(8, seed=7), graph_of(8, seed=8)
    model, hyper = untrained(PER_GRAPH, graph, width=16)
    path = save_itinerary_checkpoint(tmp_path / "g.pt", model.module, hyper, PER_GRAPH,
                                     graph.fingerprint(),
                                     training_summary(instances=0, seconds=0.0))
    specs = {spec.architecture: spec for spec in model_specs()}
    back = specs[PER_GRAPH].factory(ModelOptions(checkpoint=str(path)))
    assert back.metadata.graph_fingerprint == graph.fingerprint()
    np.testing.assert_allclose(outputs(back, graph), outputs(model, graph), rtol=1e-6)
    with pytest.raises(ModelError, match=r"trained for another graph.*maneuver train itinerary"):
        GuidedOrder(back).order(Mission.create(other, 0, 5, [1, 2]))
    with pytest.raises(ModelError, match="architecture"):
        model_factory(AGNOSTIC, "itinerary", build_itinerary_gcn)(
            ModelOptions(checkpoint=str(path)))


def test_agnostic_checkpoint_round_trip_serves_any_graph(tmp_path):
    graph, other = graph_of(8, seed=7), graph_of(13, seed=9)
    model, hyper = untrained(AGNOSTIC, graph, width=16)
    path = save_itinerary_checkpoint(tmp_path / "a.pt", model.module, hyper, AGNOSTIC, None,
                                     training_summary(instances=0, seconds=0.0))
    back = model_factory(AGNOSTIC, "itinerary", build_itinerary_gcn)(
        ModelOptions(checkpoint=str(path)))
    assert back.metadata.graph_fingerprint is None
    for g in (graph, other):
        np.testing.assert_allclose(outputs(back, g), outputs(model, g), rtol=1e-6)
    order = GuidedOrder(back).order(Mission.create(other, 0, 12, [3, 5, 7]))
    assert sorted(order.tolist()) == [3, 5, 7]
    with pytest.raises(ValueError, match="must be None"):
        save_itinerary_checkpoint(tmp_path / "b.pt", model.module, hyper, AGNOSTIC,
                                  graph.fingerprint(), {})
    with pytest.raises(ValueError, match="fingerprint"):
        save_itinerary_checkpoint(tmp_path / "c.pt", model.module, hyper, PER_GRAPH, None, {})


def test_model_specs_name_both_architectures():
    specs = model_specs()
    assert [(s.name, s.architecture) for s in specs] == [
        ("gcn_itinerary", PER_GRAPH), ("gcn_itinerary_agnostic", AGNOSTIC)]
    assert all(s.extra == "learn" and s.applies_to == ("itinerary",) for s in specs)


# -- a tiny overfit check: the path from examples to a right answer --------------------

@pytest.mark.parametrize("architecture", [PER_GRAPH, AGNOSTIC])
def test_a_few_hundred_adam_steps_fit_twenty_examples(architecture):
    graph = random_connected_graph(6, 0.5, seed=11, weight_range=(1, 1000))
    dist = shortest_paths(graph).dist
    rng = np.random.default_rng(3)
    current, dest, mandatory, label = [], [], [], []
    seen = set()
    while len(label) < 20:
        nodes = rng.permutation(6)
        k = int(rng.integers(2, 4))
        key = (int(nodes[0]), int(nodes[1]), tuple(sorted(nodes[2:2 + k].tolist())))
        if key in seen:
            continue
        seen.add(key)
        mask = np.zeros(6, dtype=bool)
        mask[nodes[2:2 + k]] = True
        current.append(key[0])
        dest.append(key[1])
        mandatory.append(mask)
        label.append(brute_force_order(dist, key[0], key[1], list(key[2]))[0])
    current, dest = np.array(current), np.array(dest)
    mandatory, label = np.array(mandatory), torch.tensor(label)
    if architecture == PER_GRAPH:
        x = encoding.thesis_features_batch(current, dest, mandatory)
    else:
        x = encoding.agnostic_features_from_matrix(dist, current, dest, mandatory)
    x, mask = torch.from_numpy(x), torch.from_numpy(mandatory)
    torch.manual_seed(0)
    net = build_itinerary_gcn(**default_hyperparameters(architecture, graph, width=32))
    adjacency = graph_adjacency(graph, architecture)
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-2)
    net.train()
    for _ in range(300):  # Eq. 3.10: cross-entropy over the remaining mandatory nodes
        optimizer.zero_grad()
        loss = torch.nn.functional.nll_loss(masked_log_softmax(net(x, adjacency), mask), label)
        loss.backward()
        optimizer.step()
    net.eval()
    with torch.no_grad():
        predicted = net(x, adjacency).masked_fill(~mask, float("-inf")).argmax(dim=1)
    assert (predicted == label).float().mean().item() == 1.0


def test_the_plugin_registers_the_same_models_lazily() -> None:
    """The plugin names the factories lazily (registration imports no torch); they are
    the ones ``model_specs()`` builds, with the same architecture and extra."""
    from maneuver.problems.itinerary import plugin
    from maneuver.specs import resolve

    registered = {spec.name: spec for spec in plugin.maneuver_register_models()}
    built = {spec.name: spec for spec in model_specs()}
    assert set(registered) == set(built)
    for name, spec in registered.items():
        assert spec.architecture == built[name].architecture
        assert (spec.requires, spec.extra, spec.applies_to) == \
            (built[name].requires, built[name].extra, built[name].applies_to)
        assert resolve(spec.config) is built[name].config
        assert resolve(spec.factory).__name__ == built[name].factory.__name__
