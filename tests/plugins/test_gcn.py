"""The generic GCN: Eq. 3.7 propagation, dense/sparse agreement, readouts, masking."""

from __future__ import annotations

import math

import numpy as np
import pytest

from maneuver.testing import needs_extra

torch = needs_extra("torch", "learn")

from maneuver.plugins.learning.gcn import (  # noqa: E402
    DENSE_MAX_NODES,
    GcnNetwork,
    block_diagonal,
    masked_log_softmax,
    normalized_adjacency,
    pad_by_graph,
    propagate,
)


def random_arcs(n: int, m: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    tails = rng.integers(0, n, m)
    heads = rng.integers(0, n, m)
    return tails, heads, rng.uniform(0.1, 2.0, m)


def test_normalized_adjacency_of_a_three_node_path_by_hand():
    # path 0 - 1 - 2: degrees of A + I are 2, 3, 2
    matrix = normalized_adjacency(3, [0, 1], [1, 2]).numpy()
    expected = np.array([[1 / 2, 1 / math.sqrt(6), 0.0],
                         [1 / math.sqrt(6), 1 / 3, 1 / math.sqrt(6)],
                         [0.0, 1 / math.sqrt(6), 1 / 2]])
    np.testing.assert_allclose(matrix, expected, rtol=1e-6)


def test_weighted_adjacency_by_hand_and_duplicates_keep_the_largest_weight():
    # edge 0-1 of weight 3 given twice (once reversed, once lighter), node 2 alone
    matrix = normalized_adjacency(3, [0, 1, 0], [1, 0, 1], [3.0, 3.0, 1.0]).numpy()
    expected = np.array([[1 / 4, 3 / 4, 0.0], [3 / 4, 1 / 4, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(matrix, expected, rtol=1e-6)


@pytest.mark.parametrize("weighted", [False, True])
def test_normalized_adjacency_is_symmetric_and_sparse_equals_dense(weighted):
    tails, heads, weights = random_arcs(30, 80, seed=1)
    dense = normalized_adjacency(30, tails, heads, weights if weighted else None)
    sparse = normalized_adjacency(30, tails, heads, weights if weighted else None, sparse=True)
    assert not dense.is_sparse and sparse.is_sparse
    torch.testing.assert_close(dense, dense.T)
    torch.testing.assert_close(sparse.to_dense(), dense)


def test_size_threshold_chooses_the_layout():
    assert not normalized_adjacency(DENSE_MAX_NODES, [0], [1]).is_sparse
    assert normalized_adjacency(DENSE_MAX_NODES + 1, [0], [1]).is_sparse


def test_bad_arcs_are_refused():
    with pytest.raises(ValueError, match="out of range"):
        normalized_adjacency(3, [0], [3])
    with pytest.raises(ValueError, match=">= 0"):
        normalized_adjacency(3, [0], [1], [-1.0])


@pytest.mark.parametrize("readout", ["flatten", "per_node"])
def test_dense_and_sparse_paths_give_the_same_outputs(readout):
    torch.manual_seed(0)
    tails, heads, _ = random_arcs(12, 30, seed=2)
    dense = normalized_adjacency(12, tails, heads)
    sparse = normalized_adjacency(12, tails, heads, sparse=True)
    net = GcnNetwork(in_features=3, width=16, readout=readout, n_nodes=12)
    x = torch.rand(5, 12, 3)
    for mode in (net.train, net.eval):  # batch statistics and running statistics
        mode()
        torch.manual_seed(1)
        a = net(x, dense)
        torch.manual_seed(1)  # same dropout draw
        b = net(x, sparse)
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-5)
    gradients = []
    for adjacency in (dense, sparse):  # training through torch.sparse.mm
        net.zero_grad()
        net.eval()
        net(x, adjacency).square().sum().backward()
        gradients.append([p.grad.clone() for p in net.parameters()])
    for g_dense, g_sparse in zip(*gradients, strict=True):
        torch.testing.assert_close(g_dense, g_sparse, rtol=1e-4, atol=1e-5)


def test_sparse_propagation_of_a_batch_equals_one_by_one():
    tails, heads, _ = random_arcs(9, 20, seed=3)
    sparse = normalized_adjacency(9, tails, heads, sparse=True)
    h = torch.rand(4, 9, 7)
    batched = propagate(sparse, h)
    for b in range(4):
        torch.testing.assert_close(batched[b], sparse.to_dense() @ h[b])


def test_flatten_readout_shapes():
    adjacency = normalized_adjacency(6, [0, 1, 2, 3, 4], [1, 2, 3, 4, 5])
    node = GcnNetwork(readout="flatten", n_nodes=6)
    value = GcnNetwork(readout="flatten", head="value", n_nodes=6)
    x = torch.rand(4, 6, 3)
    assert node(x, adjacency).shape == (4, 6)
    assert value(x, adjacency).shape == (4,)
    assert node.width == 100 and node.depth == 3  # the thesis' defaults
    with pytest.raises(ValueError, match="6 nodes"):
        node(torch.rand(4, 7, 3), normalized_adjacency(7, [0], [1]))
    with pytest.raises(ValueError, match="n_nodes"):
        GcnNetwork(readout="flatten")


def two_graphs() -> tuple[list[torch.Tensor], list[torch.Tensor]]:
    sizes = (5, 8)
    adjacencies, features = [], []
    for g, n in enumerate(sizes):
        tails, heads, weights = random_arcs(n, 2 * n, seed=10 + g)
        adjacencies.append(normalized_adjacency(n, tails, heads, weights))
        features.append(torch.rand(n, 5, generator=torch.Generator().manual_seed(g)))
    return adjacencies, features


def test_per_node_readout_serves_two_graphs_of_different_sizes_in_one_batch():
    torch.manual_seed(0)
    net = GcnNetwork(in_features=5, width=16, readout="per_node")
    net.eval()
    adjacencies, features = two_graphs()
    block, graph_index = block_diagonal(adjacencies)
    logits = net(torch.cat(features), block, graph_index)
    assert logits.shape == (13,)
    torch.testing.assert_close(graph_index, torch.tensor([0] * 5 + [1] * 8))
    # each graph alone (shared-adjacency layout) gives the same logits
    for g, (adjacency, x) in enumerate(zip(adjacencies, features, strict=True)):
        alone = net(x[None], adjacency)[0]
        torch.testing.assert_close(logits[graph_index == g], alone, rtol=1e-5, atol=1e-5)
    padded, valid = pad_by_graph(logits, graph_index)
    assert padded.shape == (2, 8) and valid.sum(dim=1).tolist() == [5, 8]
    probabilities = masked_log_softmax(padded, valid).exp()
    torch.testing.assert_close(probabilities.sum(dim=1), torch.ones(2))
    assert (probabilities[0, 5:] == 0).all()
    values = GcnNetwork(in_features=5, width=16, readout="per_node", head="value").eval()
    assert values(torch.cat(features), block, graph_index).shape == (2,)


def test_per_node_readout_is_permutation_equivariant():
    torch.manual_seed(0)
    net = GcnNetwork(in_features=5, width=16, readout="per_node").eval()
    adjacencies, features = two_graphs()
    tails, heads, weights = random_arcs(8, 16, seed=11)
    permutation = np.random.default_rng(5).permutation(8)
    inverse = np.argsort(permutation)  # node v of graph 1 becomes node inverse[v]
    permuted = normalized_adjacency(8, inverse[tails], inverse[heads], weights)
    x = features[1][torch.from_numpy(permutation)]
    block, graph_index = block_diagonal([adjacencies[0], adjacencies[1]])
    original = net(torch.cat(features), block, graph_index)
    block, graph_index = block_diagonal([adjacencies[0], permuted])
    moved = net(torch.cat([features[0], x]), block, graph_index)
    torch.testing.assert_close(moved[:5], original[:5], rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(moved[5:], original[5:][torch.from_numpy(permutation)],
                               rtol=1e-5, atol=1e-5)


def test_masked_log_softmax_gives_zero_to_masked_nodes_and_sums_to_one():
    logits = torch.tensor([[5.0, 1.0, 2.0, 9.0], [0.0, 0.0, 0.0, 0.0]], requires_grad=True)
    mask = torch.tensor([[False, True, True, False], [True, False, False, False]])
    log_p = masked_log_softmax(logits, mask)
    p = log_p.exp()
    assert (p[~mask] == 0).all()
    torch.testing.assert_close(p.sum(dim=1), torch.ones(2))
    torch.testing.assert_close(p[0, 1:3], torch.softmax(torch.tensor([1.0, 2.0]), dim=0))
    log_p[mask].sum().backward()  # finite gradients despite the -inf entries
    assert torch.isfinite(logits.grad).all()
    with pytest.raises(ValueError, match="no allowed entry"):
        masked_log_softmax(logits, torch.zeros(2, 4, dtype=torch.bool))
