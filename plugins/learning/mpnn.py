"""Edge-conditioned message passing networks in plain torch (Gilmer et al., 2017;
thesis §2.3, §6.2.4, Algorithm 6).

Generic: nothing here knows what a node or an edge feature means; the DTNU problem
builds its graph encoding and model on it (``maneuver.problems.dtnu.learning``).

A message passing layer (Algorithm 6) gives node ``i`` the new features
``h'_i = Σ_{(j → i) ∈ E} MLP(e_ji) h_j``: a two-layer perceptron maps the features
of each edge to an ``(out x in)`` matrix applied to the features of the edge's
source.  Sums run over the edge list with ``index_add_`` (no torch-geometric): an
edge ``(j, i)`` of ``edge_index`` (row 0 the source, row 1 the target) carries a
message from ``j`` to ``i`` only; a graph whose information should flow both ways
lists both directions.

:class:`MpnnNetwork` is the thesis' network (§6.2.4.1): an input projection to
``width`` features, ``layers`` message passing layers (thesis: 5 layers, 32
features, edge MLPs with 128 hidden units), each followed by batch normalization
and ReLU (no ReLU after the last, §6.2.4), a residual skip connection to the
preceding layer, dropout before the output layer (thesis: keep rate 0.9, i.e.
``dropout=0.1``) and a linear output of one logit per node.  The sigmoid of a
logit is the probability of the node's label; train with
``binary_cross_entropy_with_logits`` on the labelled nodes only (the thesis' active
nodes) and, by default, ``torch.optim.Adagrad(params, lr=1e-4)`` (§6.2.4.1:
adagrad, initial learning rate ``1e-4``; :data:`DEFAULT_OPTIMIZER`).

**Batches of graphs of different sizes**: :func:`collate_graphs` stacks the nodes of
every graph, offsets each graph's edge indices by the nodes before it and returns
``graph_index`` (the graph of each node); message passing never crosses graphs, and
per-node outputs come back flat (split them with :func:`split_by_graph`).  In eval
mode a batch gives the same outputs as its graphs one at a time (batch norm then
uses its running statistics).

**Cost.**  The edge MLP dominates (``E x hidden x out x in`` multiply-adds per
layer).  Edge features are usually few distinct rows (one-hot classes and flags), so
the MLP runs on the distinct rows only and its matrices are gathered per edge
(``unique_edges=True``, the default); the result is the same as running it on every
edge.  When the distinct rows are few (``R * N <= 4 E``), a layer multiplies every
node by every row's matrix in one product and each edge picks its message, instead
of gathering one matrix per edge.  In inference (eval mode, no gradient) the matrix
of each distinct row is memoized while the weights are unchanged, so a search that
calls the network at every d-OR node pays the edge MLP only for rows it has not
seen.

This module imports torch at the top: it is only imported when a learned component
or a training command is used (the ``learn`` extra).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

#: The thesis' optimizer and learning rate (§6.2.4.1), for the training code.
DEFAULT_OPTIMIZER = ("adagrad", 1e-4)


def default_optimizer(parameters, lr: float = DEFAULT_OPTIMIZER[1]) -> torch.optim.Optimizer:
    """``torch.optim.Adagrad(parameters, lr=1e-4)``: the thesis' training default."""
    return torch.optim.Adagrad(parameters, lr=lr)


class EdgeConditionedConv(nn.Module):
    """One message passing layer (Algorithm 6): ``h'_i = Σ_j MLP(e_ji) h_j``.

    ``MLP``: ``Linear(edge_features, edge_hidden) -> ReLU -> Linear(edge_hidden,
    out_features * in_features)``, read as one ``(out, in)`` matrix per edge.
    """

    def __init__(self, in_features: int, out_features: int, edge_features: int,
                 edge_hidden: int = 128, unique_edges: bool = True) -> None:
        super().__init__()
        self.in_features = in_features
        self.out_features = out_features
        self.unique_edges = unique_edges
        self.edge_mlp = nn.Sequential(
            nn.Linear(edge_features, edge_hidden), nn.ReLU(),
            nn.Linear(edge_hidden, out_features * in_features))
        # Messages are sums of matrix-vector products: start with matrices whose
        # products keep the scale of the features (as a Linear layer's init would).
        last = self.edge_mlp[2]
        assert isinstance(last, nn.Linear)
        nn.init.uniform_(last.weight, -1.0 / edge_hidden, 1.0 / edge_hidden)
        nn.init.uniform_(last.bias, -in_features ** -0.5, in_features ** -0.5)
        self._memo: dict[bytes, torch.Tensor] = {}
        self._memo_version: tuple[object, ...] = ()

    def edge_matrices(self, edge_features: torch.Tensor,
                      distinct: tuple[torch.Tensor, torch.Tensor] | None = None) -> torch.Tensor:
        """``(E, out, in)``: the matrix of every edge.  ``distinct``: ``(rows,
        inverse)`` of ``torch.unique(edge_features, dim=0, return_inverse=True)``, when
        the caller computed it once for several layers."""
        if not self.unique_edges:
            return self.edge_mlp(edge_features).view(-1, self.out_features, self.in_features)
        rows, inverse = distinct if distinct is not None else distinct_rows(edge_features)
        return self._row_matrices(rows)[inverse]

    def _row_matrices(self, rows: torch.Tensor) -> torch.Tensor:
        """``(R, out, in)``: the matrix of each distinct row (memoized in inference)."""
        if self.training or torch.is_grad_enabled():
            return self.edge_mlp(rows).view(-1, self.out_features, self.in_features)
        return self._frozen_matrices(rows)

    def _frozen_matrices(self, rows: torch.Tensor) -> torch.Tensor:
        """Inference: the matrix of each distinct edge-feature row, memoized while the
        weights stay the same (parameter storage and version: an optimizer step or a
        ``load_state_dict`` changes them).  Edge features of an encoding take few
        values, so after the first graphs the edge MLP rarely runs at all."""
        version = tuple((p.data_ptr(), p._version, str(p.device))
                        for p in self.edge_mlp.parameters())
        if version != self._memo_version:
            self._memo.clear()
            self._memo_version = version
        keys = [bytes(row) for row in rows.detach().cpu().numpy()]
        missing = [i for i, key in enumerate(keys) if key not in self._memo]
        if missing:
            fresh = self.edge_mlp(rows[missing]).view(-1, self.out_features, self.in_features)
            for i, matrix in zip(missing, fresh, strict=True):
                self._memo[keys[i]] = matrix
        return torch.stack([self._memo[key] for key in keys])

    def forward(self, h: torch.Tensor, edge_index: torch.Tensor, edge_features: torch.Tensor,
                distinct: tuple[torch.Tensor, torch.Tensor] | None = None) -> torch.Tensor:
        out = h.new_zeros(h.shape[0], self.out_features)
        if edge_index.shape[1] == 0:
            return out
        source, target = edge_index[0], edge_index[1]
        if self.unique_edges:
            rows, inverse = distinct if distinct is not None else distinct_rows(edge_features)
            if rows.shape[0] * h.shape[0] <= edge_index.shape[1] * 4:
                # few distinct rows: every node through every row's matrix in one
                # product, then each edge picks its (source, row) message
                matrices = self._row_matrices(rows)                   # (R, out, in)
                flat = matrices.reshape(-1, self.in_features)         # (R*out, in)
                products = (h @ flat.t()).view(h.shape[0], -1, self.out_features)
                messages = products[source, inverse]
                return out.index_add_(0, target, messages)
        matrices = self.edge_matrices(edge_features, distinct)
        messages = torch.bmm(matrices, h[source].unsqueeze(-1)).squeeze(-1)
        return out.index_add_(0, target, messages)


def distinct_rows(edge_features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``(rows, inverse)``: the distinct rows of ``edge_features`` and, per edge, its row."""
    if edge_features.device.type == "cpu" and not edge_features.requires_grad:
        # numpy's 1-D unique over rows seen as opaque bytes: much faster than
        # torch.unique(dim=0) on small inputs
        array = np.ascontiguousarray(edge_features.numpy())
        keys = array.view(np.dtype((np.void, array.dtype.itemsize * array.shape[1]))).ravel()
        _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
        return (edge_features[torch.from_numpy(first)],
                torch.from_numpy(inverse.reshape(-1).astype(np.int64)))
    rows, inverse = torch.unique(edge_features, dim=0, return_inverse=True)
    return rows, inverse


class MpnnNetwork(nn.Module):
    """The MPNN of thesis §6.2.4.1: ``forward(node_features (N, node_in), edge_index
    (2, E), edge_features (E, edge_in)) -> logits (N,)``, one per node.

    ``width`` node features in every layer (thesis 32), ``layers`` message passing
    layers (thesis 5), ``edge_hidden`` hidden units of each layer's edge MLP (thesis
    128), ``residual`` skip connections, ``batch_norm`` after each layer, ``dropout``
    before the output (thesis keep rate 0.9: 0.1).
    """

    def __init__(self, node_in: int, edge_in: int, width: int = 32, layers: int = 5,
                 edge_hidden: int = 128, residual: bool = True, batch_norm: bool = True,
                 dropout: float = 0.1, unique_edges: bool = True) -> None:
        super().__init__()
        for name, value in (("node_in", node_in), ("edge_in", edge_in), ("width", width),
                            ("layers", layers), ("edge_hidden", edge_hidden)):
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if not 0.0 <= dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {dropout}")
        self.node_in, self.edge_in, self.width = node_in, edge_in, width
        self.residual = residual
        self.input = nn.Linear(node_in, width)
        self.convs = nn.ModuleList(
            EdgeConditionedConv(width, width, edge_in, edge_hidden, unique_edges)
            for _ in range(layers))
        self.norms = nn.ModuleList(
            nn.BatchNorm1d(width) if batch_norm else nn.Identity() for _ in range(layers))
        self.dropout = nn.Dropout(dropout)
        self.output = nn.Linear(width, 1)

    def embed(self, node_features: torch.Tensor, edge_index: torch.Tensor,
              edge_features: torch.Tensor) -> torch.Tensor:
        """Node features after the last message passing layer ``(N, width)``."""
        h = self.input(node_features)
        distinct = distinct_rows(edge_features) if edge_features.shape[0] else None
        last = len(self.convs) - 1
        for k, (conv, norm) in enumerate(zip(self.convs, self.norms, strict=True)):
            z = norm(conv(h, edge_index, edge_features, distinct))
            if k < last:
                z = torch.relu(z)
            h = z + h if self.residual else z
        return h

    def forward(self, node_features: torch.Tensor, edge_index: torch.Tensor,
                edge_features: torch.Tensor) -> torch.Tensor:
        h = self.embed(node_features, edge_index, edge_features)
        return self.output(self.dropout(h)).squeeze(-1)


@dataclass(frozen=True)
class GraphBatch:
    """Graphs stacked for one forward pass: ``graph_index (N,)`` is the graph of each
    node, ``sizes`` the node count of each graph."""

    node_features: torch.Tensor
    edge_index: torch.Tensor
    edge_features: torch.Tensor
    graph_index: torch.Tensor
    sizes: tuple[int, ...]

    def to(self, device: torch.device | str) -> GraphBatch:
        return GraphBatch(self.node_features.to(device), self.edge_index.to(device),
                          self.edge_features.to(device), self.graph_index.to(device),
                          self.sizes)


def collate_graphs(graphs: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]],
                   device: torch.device | str = "cpu") -> GraphBatch:
    """Stack ``(node_features (K, Fn), edge_index (2, E), edge_features (E, Fe))`` of
    several graphs: nodes concatenated, edge indices offset by the nodes before."""
    if not graphs:
        raise ValueError("collate_graphs: no graph to batch")
    sizes = tuple(int(nodes.shape[0]) for nodes, _, _ in graphs)
    offsets = np.cumsum((0, *sizes[:-1]))
    node_features = np.concatenate([nodes for nodes, _, _ in graphs]).astype(np.float32,
                                                                             copy=False)
    edge_index = np.concatenate([np.asarray(edges, dtype=np.int64).reshape(2, -1) + offset
                                 for (_, edges, _), offset in zip(graphs, offsets,
                                                                  strict=True)], axis=1)
    edge_features = np.concatenate(
        [np.asarray(features, dtype=np.float32).reshape(-1, _edge_width(graphs))
         for _, _, features in graphs])
    graph_index = np.repeat(np.arange(len(graphs), dtype=np.int64), sizes)
    return GraphBatch(torch.from_numpy(node_features).to(device),
                      torch.from_numpy(edge_index).to(device),
                      torch.from_numpy(edge_features).to(device),
                      torch.from_numpy(graph_index).to(device), sizes)


def _edge_width(graphs: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> int:
    """The edge feature width shared by ``graphs``."""
    widths = {int(features.shape[1]) for _, _, features in graphs
              if np.ndim(features) == 2}
    if len(widths) != 1:
        raise ValueError(f"collate_graphs: the graphs' edge features differ in width "
                         f"({sorted(widths)})")
    return widths.pop()


def split_by_graph(values: torch.Tensor, sizes: Sequence[int]) -> list[torch.Tensor]:
    """Per-node ``values (N, ...)`` of a batch back to one tensor per graph."""
    return list(torch.split(values, list(sizes)))


def masked_bce_with_logits(logits: torch.Tensor, labels: torch.Tensor,
                           mask: torch.Tensor) -> torch.Tensor:
    """The thesis' loss (§6.2.4): mean binary cross-entropy over the labelled nodes
    (``mask``), from logits (numerically stable)."""
    if not bool(mask.any()):
        return logits.sum() * 0.0
    return nn.functional.binary_cross_entropy_with_logits(logits[mask], labels[mask].float())
