"""Graph convolutional networks in plain torch (Kipf and Welling, 2017; thesis §3.2.2).

Generic: nothing here knows what a node or a feature means; the itinerary problem
builds its encodings and models on it (``maneuver.problems.itinerary.learning``).

Two ways to batch, matching the two model families of the thesis and its future
work:

- **one graph, many instances** (the per-graph model of §3.2.2.2 / §3.3.2.1):
  ``features`` is ``(B, n, F)`` and ``adjacency`` one ``(n, n)`` matrix shared by
  the batch (dense, or torch sparse COO: the sparse product runs on the
  ``(n, B*F)`` reshaped features, one ``torch.sparse.mm`` per layer);
- **many graphs of different sizes** (the graph-agnostic model, §7.2 future work 2):
  ``features`` is ``(N, F)`` with the nodes of every graph stacked,
  ``adjacency`` the block-diagonal ``(N, N)`` sparse matrix of
  :func:`block_diagonal`, and ``graph_index`` ``(N,)`` the graph of each node
  (``0..G-1``); pooling is an ``index_add_`` over ``graph_index`` (no
  torch-geometric).  Node logits come back flat ``(N,)``; :func:`pad_by_graph`
  turns them into ``(G, n_max)`` plus a validity mask for :func:`masked_log_softmax`.

This module imports torch at the top: it is only imported when a learned component
or a training command is used (the ``learn`` extra).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

from maneuver.plugins.learning.arguments import require_one_of

#: Up to this many nodes the normalized adjacency is a dense matrix: a dense
#: ``(n, n)`` float32 product beats a sparse one on small graphs (the thesis' graphs
#: have tens of nodes) and 2048^2 floats are 16 MiB; above it the matrix is torch
#: sparse COO (memory ``O(n + m)``).
DENSE_MAX_NODES = 2048

READOUTS = ("flatten", "per_node")
HEADS = ("node", "value")


def normalized_adjacency(n: int, tails: np.ndarray | Sequence[int],
                         heads: np.ndarray | Sequence[int],
                         weights: np.ndarray | Sequence[float] | None = None, *,
                         symmetrize: bool = True, sparse: bool | None = None,
                         dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """The propagation matrix ``D~^-1/2 (A + I) D~^-1/2`` of Eq. 3.7 (Kipf and Welling).

    ``tails``/``heads`` are arcs ``0..n-1``.  ``weights=None`` gives the binary
    adjacency ``A`` of the thesis (§3.1, §3.2.2); weights given (``>= 0``) are the
    entries of ``A`` for a weighted propagation (the graph-agnostic model passes
    ``exp(-w / mean w)``: near neighbours weigh more); the self loops of ``I`` weigh 1
    either way.  ``D~`` is the diagonal of the row sums of ``A + I``.

    ``symmetrize=True`` (default) uses every arc in both directions (an undirected
    graph given by its edges once, or a directed one whose information should flow
    both ways); arcs given twice keep their largest weight.  The result is then
    symmetric.  ``sparse=None`` chooses dense up to :data:`DENSE_MAX_NODES` nodes,
    torch sparse COO (coalesced) above.
    """
    if n < 1:
        raise ValueError(f"normalized_adjacency: n must be >= 1, got {n}")
    tails = np.asarray(tails, dtype=np.int64).ravel()
    heads = np.asarray(heads, dtype=np.int64).ravel()
    values = (np.ones(tails.size) if weights is None
              else np.asarray(weights, dtype=np.float64).ravel())
    if not tails.shape == heads.shape == values.shape:
        raise ValueError("normalized_adjacency: tails, heads and weights differ in length")
    if tails.size and (min(tails.min(), heads.min()) < 0 or max(tails.max(), heads.max()) >= n):
        raise ValueError("normalized_adjacency: arc endpoint out of range 0..n-1")
    if values.size and (not np.isfinite(values).all() or values.min() < 0):
        raise ValueError("normalized_adjacency: weights must be finite and >= 0")
    keep = tails != heads  # self loops come from the identity only
    tails, heads, values = tails[keep], heads[keep], values[keep]
    if symmetrize:
        tails, heads = np.concatenate([tails, heads]), np.concatenate([heads, tails])
        values = np.concatenate([values, values])
    # one entry per (tail, head): the largest weight (order: key, then weight)
    order = np.lexsort((values, heads, tails))
    tails, heads, values = tails[order], heads[order], values[order]
    if tails.size:
        last = np.ones(tails.size, dtype=bool)
        last[:-1] = (tails[1:] != tails[:-1]) | (heads[1:] != heads[:-1])
        tails, heads, values = tails[last], heads[last], values[last]
    loops = np.arange(n, dtype=np.int64)
    rows = np.concatenate([tails, loops])
    cols = np.concatenate([heads, loops])
    data = np.concatenate([values, np.ones(n)])
    degree = np.bincount(rows, weights=data, minlength=n)  # >= 1: the self loop
    scale = 1.0 / np.sqrt(degree)
    data = data * scale[rows] * scale[cols]
    if sparse is None:
        sparse = n > DENSE_MAX_NODES
    if sparse:
        indices = torch.from_numpy(np.stack([rows, cols]))
        return torch.sparse_coo_tensor(indices, torch.from_numpy(data).to(dtype), (n, n),
                                       check_invariants=False).coalesce()
    dense = np.zeros((n, n), dtype=np.float64)
    dense[rows, cols] = data
    return torch.from_numpy(dense).to(dtype)


def propagate(adjacency: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
    """``adjacency @ h`` for ``h`` of shape ``(n, F)`` or ``(B, n, F)``.

    Sparse ``adjacency``: the batch is folded into the columns (``(n, B*F)``) so one
    ``torch.sparse.mm`` serves the whole batch.
    """
    if not adjacency.is_sparse:
        return torch.matmul(adjacency, h)
    if h.dim() == 2:
        return torch.sparse.mm(adjacency, h)
    batch, n, width = h.shape
    folded = h.transpose(0, 1).reshape(n, batch * width)
    return torch.sparse.mm(adjacency, folded).reshape(n, batch, width).transpose(0, 1)


def block_diagonal(adjacencies: Sequence[torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
    """The block-diagonal sparse adjacency of several graphs and their ``graph_index``.

    Each matrix (dense or sparse, ``(n_g, n_g)``) becomes a diagonal block; the
    result is a coalesced sparse COO ``(N, N)`` with ``N = sum n_g`` and
    ``graph_index`` (int64, ``(N,)``) holds ``g`` for the nodes of graph ``g``.
    """
    if not adjacencies:
        raise ValueError("block_diagonal: no graphs")
    indices, values, index = [], [], []
    offset = 0
    for g, matrix in enumerate(adjacencies):
        if matrix.dim() != 2 or matrix.shape[0] != matrix.shape[1]:
            raise ValueError(f"block_diagonal: graph {g} adjacency is not square")
        coo = (matrix if matrix.is_sparse else matrix.to_sparse()).coalesce()
        indices.append(coo.indices() + offset)
        values.append(coo.values())
        size = int(matrix.shape[0])
        index.append(torch.full((size,), g, dtype=torch.int64, device=matrix.device))
        offset += size
    merged = torch.sparse_coo_tensor(torch.cat(indices, dim=1), torch.cat(values),
                                     (offset, offset), check_invariants=False)
    return merged.coalesce(), torch.cat(index)


def graph_sizes(graph_index: torch.Tensor, num_graphs: int | None = None) -> torch.Tensor:
    """Nodes per graph (int64, ``(G,)``) of a ``graph_index`` vector."""
    count = int(graph_index.max()) + 1 if num_graphs is None else num_graphs
    return torch.bincount(graph_index, minlength=count)


def pad_by_graph(values: torch.Tensor, graph_index: torch.Tensor,
                 num_graphs: int | None = None,
                 fill: float = 0.0) -> tuple[torch.Tensor, torch.Tensor]:
    """Flat per-node ``values`` ``(N,)`` to ``(G, n_max)`` plus a bool mask of real nodes.

    Nodes of a graph keep their order (``graph_index`` must list each graph's nodes
    contiguously, as :func:`block_diagonal` does).
    """
    sizes = graph_sizes(graph_index, num_graphs)
    count, width = int(sizes.numel()), int(sizes.max())
    starts = torch.cumsum(sizes, 0) - sizes
    position = torch.arange(values.shape[0], device=values.device) - starts[graph_index]
    padded = values.new_full((count, width), fill)
    padded[graph_index, position] = values
    valid = torch.zeros((count, width), dtype=torch.bool, device=values.device)
    valid[graph_index, position] = True
    return padded, valid


def masked_log_softmax(logits: torch.Tensor, mask: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """``log softmax`` (Eq. 3.9) over the entries where ``mask`` is True.

    Masked entries get ``-inf`` (probability exactly 0): the recursive order of
    §3.3.2.2 may only choose a remaining mandatory node.  Every row needs one True.
    """
    mask = mask.to(torch.bool)
    if not bool(mask.any(dim=dim).all()):
        raise ValueError("masked_log_softmax: a row has no allowed entry")
    return torch.log_softmax(logits.masked_fill(~mask, float("-inf")), dim=dim)


def mean_pool(h: torch.Tensor, graph_index: torch.Tensor | None,
              num_graphs: int | None = None) -> torch.Tensor:
    """Mean node embedding per graph: ``(B, n, W) -> (B, W)`` or flat ``(N, W) -> (G, W)``."""
    if graph_index is None:
        return h.mean(dim=-2)
    sizes = graph_sizes(graph_index, num_graphs)
    total = h.new_zeros((int(sizes.numel()), h.shape[-1])).index_add_(0, graph_index, h)
    return total / sizes.clamp(min=1).unsqueeze(-1).to(h.dtype)


class GraphConvolution(nn.Module):
    """One layer of Eq. 3.7 without its activation: ``Â H θ (+ bias)``.

    ``Â`` is the matrix of :func:`normalized_adjacency`, given at call time so one
    layer serves any graph.  The bias is off by default when a batch norm follows
    (its shift makes a bias redundant).
    """

    def __init__(self, in_features: int, out_features: int, bias: bool = True) -> None:
        super().__init__()
        self.linear = nn.Linear(in_features, out_features, bias=bias)

    def forward(self, h: torch.Tensor, adjacency: torch.Tensor) -> torch.Tensor:
        return propagate(adjacency, self.linear(h))


class GcnNetwork(nn.Module):
    """A stack of graph convolutions and a readout (thesis §3.2.2.2, §3.3.2.1, §4.2).

    - ``depth`` graph convolutions of ``width`` features (thesis: 3 of 100), each
      followed by a batch norm (``batch_norm=True``; thesis decay 0.9 = torch momentum
      0.1, statistics over every node of the batch) and ReLU;
    - dropout (thesis: drop rate 0.1) between the last hidden layer and the output;
    - ``readout="flatten"`` (the thesis): the ``(n, width)`` matrix is flattened row by
      row and a fully connected layer maps it to ``n`` logits (``head="node"``:
      softmax Eq. 3.9 gives the first node §3.2 or the next mandatory node §3.3.2)
      or to one value (``head="value"``: the regression of §4.2, Eq. 4.1).  It needs
      a fixed ``n_nodes``: the model belongs to one graph;
    - ``readout="per_node"`` (graph-agnostic, §7.2 future work 2): nothing depends
      on ``n``.  Node head: a two-layer MLP scores each node from
      ``[node embedding, mean-pooled graph embedding]``; value head: a two-layer MLP
      on the mean-pooled embedding.  Permuting the nodes permutes the logits.

    ``forward(features, adjacency, graph_index=None)``: see the module docstring
    for the two batch layouts; returns logits ``(B, n)`` / ``(N,)`` or values
    ``(B,)`` / ``(G,)``.
    """

    def __init__(self, *, in_features: int = 3, width: int = 100, depth: int = 3,
                 dropout: float = 0.1, batch_norm: bool = True, readout: str = "flatten",
                 head: str = "node", n_nodes: int | None = None) -> None:
        super().__init__()
        require_one_of("readout", readout, READOUTS)
        require_one_of("head", head, HEADS)
        if in_features < 1 or width < 1 or depth < 1:
            raise ValueError("in_features, width and depth must be >= 1")
        if not 0.0 <= dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {dropout}")
        if readout == "flatten" and (n_nodes is None or n_nodes < 1):
            raise ValueError("readout 'flatten' needs n_nodes >= 1 (the graph's node count)")
        self.in_features, self.width, self.depth = in_features, width, depth
        self.readout, self.head = readout, head
        self.n_nodes = n_nodes if readout == "flatten" else None
        sizes = [in_features] + [width] * depth
        self.convolutions = nn.ModuleList(
            GraphConvolution(a, b, bias=not batch_norm) for a, b in itertools.pairwise(sizes))
        self.norms = nn.ModuleList(nn.BatchNorm1d(width, momentum=0.1) for _ in range(depth)
                                   ) if batch_norm else None
        self.dropout = nn.Dropout(dropout)
        outputs = 1 if head == "value" else None
        if readout == "flatten":
            self.output = nn.Linear(n_nodes * width, outputs or n_nodes)
        else:
            scorer_in = 2 * width if head == "node" else width
            self.output = nn.Sequential(nn.Linear(scorer_in, width), nn.ReLU(),
                                        nn.Linear(width, 1))

    def embed(self, features: torch.Tensor, adjacency: torch.Tensor) -> torch.Tensor:
        """Node embeddings after the convolutions (same layout as ``features``)."""
        h = features
        for layer, conv in enumerate(self.convolutions):
            h = conv(h, adjacency)
            if self.norms is not None:
                shape = h.shape
                h = self.norms[layer](h.reshape(-1, shape[-1])).reshape(shape)
            h = torch.relu(h)
        return h

    def forward(self, features: torch.Tensor, adjacency: torch.Tensor,
                graph_index: torch.Tensor | None = None,
                num_graphs: int | None = None) -> torch.Tensor:
        if features.dim() not in (2, 3) or features.shape[-1] != self.in_features:
            raise ValueError(f"features must be (B, n, {self.in_features}) or "
                             f"(N, {self.in_features}), got {tuple(features.shape)}")
        flat = features.dim() == 2
        if flat and self.readout == "flatten":
            raise ValueError("readout 'flatten' takes (B, n, F) features of its one graph")
        if flat and graph_index is None:
            graph_index = torch.zeros(features.shape[0], dtype=torch.int64,
                                      device=features.device)
        if self.readout == "flatten" and features.shape[1] != self.n_nodes:
            raise ValueError(f"this network was built for graphs of {self.n_nodes} nodes, "
                             f"got {features.shape[1]}")
        h = self.dropout(self.embed(features, adjacency))
        if self.readout == "flatten":
            z = self.output(h.reshape(h.shape[0], -1))
            return z.squeeze(-1) if self.head == "value" else z
        pooled = mean_pool(h, graph_index if flat else None, num_graphs)
        if self.head == "value":
            return self.output(pooled).squeeze(-1)
        context = pooled[graph_index] if flat else pooled.unsqueeze(-2).expand_as(h)
        return self.output(torch.cat([h, context], dim=-1)).squeeze(-1)
