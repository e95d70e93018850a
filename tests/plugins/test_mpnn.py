"""The generic MPNN (thesis Algorithm 6, §6.2.4.1): message passing by hand, batching of
graphs of different sizes, permutation equivariance, a few training steps."""

from __future__ import annotations

import numpy as np
import pytest

from maneuver.testing import needs_extra

torch = needs_extra("torch", "learn")

from maneuver.plugins.learning.mpnn import (  # noqa: E402
    DEFAULT_OPTIMIZER,
    EdgeConditionedConv,
    MpnnNetwork,
    collate_graphs,
    default_optimizer,
    masked_bce_with_logits,
    split_by_graph,
)

NODE_IN, EDGE_IN = 4, 6


@pytest.fixture(autouse=True)
def one_thread():
    """Tiny networks are much faster on one thread on a loaded machine."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def random_graph(nodes: int, edges: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    features = rng.integers(0, 2, (nodes, NODE_IN)).astype(np.float32)
    index = rng.integers(0, nodes, (2, edges)).astype(np.int64)
    # few distinct edge rows, as a one-hot encoding gives
    edge_features = np.eye(EDGE_IN, dtype=np.float32)[rng.integers(0, EDGE_IN, edges)]
    return features, index, edge_features


def test_a_layer_sums_edge_matrices_times_neighbour_features():
    torch.manual_seed(0)
    for unique in (True, False):
        conv = EdgeConditionedConv(3, 2, EDGE_IN, edge_hidden=8, unique_edges=unique)
        h = torch.randn(3, 3)
        index = torch.tensor([[0, 2, 1], [1, 1, 0]])  # 0->1, 2->1, 1->0
        edges = torch.eye(EDGE_IN)[[0, 1, 0]]
        out = conv(h, index, edges)
        matrices = conv.edge_mlp(edges).view(3, 2, 3)
        expected = torch.zeros(3, 2)
        for e in range(3):
            expected[index[1, e]] += matrices[e] @ h[index[0, e]]
        torch.testing.assert_close(out, expected)
        assert out[2].abs().sum() == 0  # node 2 receives no message


def test_a_batch_of_two_graphs_of_different_sizes_equals_each_alone():
    torch.manual_seed(1)
    net = MpnnNetwork(NODE_IN, EDGE_IN, width=8, layers=3, edge_hidden=16)
    graphs = [random_graph(5, 12, seed=2), random_graph(9, 30, seed=3)]
    net.train()  # move the batch-norm running statistics away from their start
    for _ in range(3):
        batch = collate_graphs(graphs)
        net(batch.node_features, batch.edge_index, batch.edge_features).sum().backward()
    net.eval()
    batch = collate_graphs(graphs)
    assert batch.sizes == (5, 9) and batch.edge_index.shape == (2, 42)
    assert batch.graph_index.tolist() == [0] * 5 + [1] * 9
    with torch.no_grad():
        together = split_by_graph(net(batch.node_features, batch.edge_index,
                                      batch.edge_features), batch.sizes)
        for graph, joint in zip(graphs, together, strict=True):
            alone = collate_graphs([graph])
            single = net(alone.node_features, alone.edge_index, alone.edge_features)
            torch.testing.assert_close(joint, single, rtol=1e-5, atol=1e-5)


def test_permuting_the_nodes_permutes_the_outputs():
    torch.manual_seed(4)
    net = MpnnNetwork(NODE_IN, EDGE_IN, width=8, layers=5, edge_hidden=16).eval()
    features, index, edges = random_graph(7, 20, seed=5)
    permutation = np.random.default_rng(6).permutation(7)
    inverse = np.argsort(permutation)  # new position of each old node
    with torch.no_grad():
        base = net(torch.from_numpy(features), torch.from_numpy(index), torch.from_numpy(edges))
        moved = net(torch.from_numpy(features[permutation]), torch.from_numpy(inverse[index]),
                    torch.from_numpy(edges))
    torch.testing.assert_close(moved, base[permutation], rtol=1e-5, atol=1e-5)


def test_an_edge_free_graph_and_the_options_are_handled():
    net = MpnnNetwork(NODE_IN, EDGE_IN, width=4, layers=2, residual=False, batch_norm=False,
                      dropout=0.0).eval()
    out = net(torch.ones(3, NODE_IN), torch.zeros(2, 0, dtype=torch.long),
              torch.zeros(0, EDGE_IN))
    assert out.shape == (3,)
    with pytest.raises(ValueError, match="dropout"):
        MpnnNetwork(NODE_IN, EDGE_IN, dropout=1.0)
    with pytest.raises(ValueError, match="layers"):
        MpnnNetwork(NODE_IN, EDGE_IN, layers=0)


@pytest.mark.parametrize("optimizer", ["adagrad", "adam"])
def test_a_few_steps_lower_the_loss_on_a_tiny_set(optimizer):
    torch.manual_seed(7)
    graphs = [random_graph(6 + k, 15 + 2 * k, seed=10 + k) for k in range(4)]
    rng = np.random.default_rng(8)
    batch = collate_graphs(graphs)
    labels = torch.from_numpy(rng.integers(0, 2, batch.node_features.shape[0]))
    mask = torch.from_numpy(rng.random(batch.node_features.shape[0]) < 0.7)
    net = MpnnNetwork(NODE_IN, EDGE_IN, width=8, layers=3, edge_hidden=16, dropout=0.0)
    # the thesis' Adagrad at lr 1e-4 moves too little in a few steps: same optimizer,
    # larger rate
    opt = (default_optimizer(net.parameters(), lr=0.05) if optimizer == "adagrad"
           else torch.optim.Adam(net.parameters(), lr=0.01))

    def loss() -> torch.Tensor:
        return masked_bce_with_logits(net(batch.node_features, batch.edge_index,
                                          batch.edge_features), labels, mask)

    net.train()
    first = loss().item()
    for _ in range(30):
        opt.zero_grad()
        value = loss()
        value.backward()
        opt.step()
    assert loss().item() < first - 0.05
    assert DEFAULT_OPTIMIZER == ("adagrad", 1e-4)


def test_the_masked_loss_ignores_unlabelled_nodes():
    logits = torch.tensor([10.0, -10.0, 3.0])
    labels = torch.tensor([1, 0, 0])
    low = masked_bce_with_logits(logits, labels, torch.tensor([True, True, False]))
    high = masked_bce_with_logits(logits, labels, torch.tensor([True, True, True]))
    assert low.item() < 1e-3 < high.item()
    assert masked_bce_with_logits(logits, labels, torch.zeros(3, dtype=torch.bool)).item() == 0


def test_inference_memo_of_edge_matrices_follows_the_weights():
    torch.manual_seed(9)
    net = MpnnNetwork(NODE_IN, EDGE_IN, width=8, layers=2, edge_hidden=16, dropout=0.0).eval()
    batch = collate_graphs([random_graph(6, 18, seed=12)])
    inputs = (batch.node_features, batch.edge_index, batch.edge_features)
    with torch.no_grad():
        memoized = net(*inputs)
        assert net.convs[0]._memo  # filled in inference
    torch.testing.assert_close(memoized, net(*inputs).detach())  # grad path: no memo
    with torch.no_grad():
        for parameter in net.convs[0].edge_mlp.parameters():
            parameter.add_(0.5)  # as an optimizer step would
        changed = net(*inputs)
    torch.testing.assert_close(changed, net(*inputs).detach())
    assert not torch.allclose(changed, memoized)
