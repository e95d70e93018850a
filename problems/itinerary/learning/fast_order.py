"""The recursive GCN order of §3.3.2.2 made fast for hundreds of mandatory nodes (§4.3.1).

Why: the policy-gradient scheme of §4.3.2 (Algorithm 3) asks the GCN for a complete
order of ``|M|`` = 300-700 mandatory nodes on a 1000-node graph for every training
instance, one forward pass per step.  :class:`~.networks.GuidedOrder` runs the
network's own ``forward`` each step: the dense ``(n, n)`` propagation matrix in all
three layers, the encoding rebuilt from :func:`~.encoding.distance_rows`, and the
per-node readout scored on every node.  :class:`FastGuidedOrder` returns the same
order (checked by the tests) with less work per step:

- **sparse propagation**: the cached propagation matrix as torch sparse CSR (a
  1000-node ``p = 0.1`` graph has about 100k entries, 10% of the dense matrix);
  measured one product by ``(1000, 100)``: CSR 0.7-1.4 ms, dense 3.2 ms, torch
  sparse COO 9.5 ms (so not the COO path of :func:`~maneuver.plugins.learning.gcn.
  propagate`);
- **first layer propagated before its linear map**: ``Â (X θ) = (Â X) θ``, so the
  first layer propagates the 5 input columns instead of the 100 hidden ones;
- **what does not change between steps is kept**: the graph's CSR matrix and its
  all-pairs distance matrix (the rows of the agnostic features: ``dist[current]``
  and ``dist[:, dest]``) are read once per graph; the features of a step are built
  from them with the same encoding functions, bit for bit;
- **readout on the remaining nodes only**: the per-node scorer runs on the rows the
  step may choose (the others are masked to ``-inf`` anyway), with the graph's mean
  embedding computed on every node as the model does;
- **batched over missions**: several missions of one graph advance together (one
  product of ``(n, B * width)`` per layer).

Measured (one torch thread, a shared 2-core machine, a 1000-node ``p = 0.1`` graph,
width 100, depth 3): ``|M|`` = 300 / 500 / 700 in 0.94 / 1.59 / 2.19 s per order
against 2.15 / 3.47 / 4.86 s for ``GuidedOrder`` (about 2.2x; the CSR products are
now about half the time); four missions of 500 together 1.35 s per order.

Exactness: every operation is the network's own (its layers, batch norms in eval
mode, its scorer), only the association order of two products and the summation
order of the sparse product differ, so logits agree with ``GuidedOrder``'s to float32
rounding (``1e-6`` relative) and the argmax, hence the order, is the same unless two
remaining nodes tie to that precision.  Measured on the 1000-node graph: the same
orders at 300 / 500 / 700 with a briefly trained network; with an untrained one
(logits spread only ``1e-4``) one order of 700 parted at step 568, where the two best
logits of ``GuidedOrder`` itself were equal in float32 (1 ulp apart here).  The first
layer's pre-activation is not
updated incrementally from step to step: the agnostic features ``dist(current, v)``
change on every row when ``current`` moves, so an update is no cheaper than the
5-column product above.

Only the per-node readout (``"gcn-itinerary-agnostic"``, or any
:class:`~maneuver.plugins.learning.gcn.GcnNetwork` with ``readout="per_node"``) is
served: the per-graph flatten readout scores every node from the whole embedding and
is left to ``GuidedOrder``.
"""

from __future__ import annotations

import warnings
import weakref
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from maneuver.errors import ModelError
from maneuver.plugins.learning.gcn import GcnNetwork
from maneuver.plugins.learning.models import LoadedModel
from maneuver.problems.itinerary.learning import encoding
from maneuver.problems.itinerary.learning.networks import (
    AGNOSTIC,
    graph_adjacency,
    recursive_orders,
)
from maneuver.problems.itinerary.model import Graph

__all__ = ["FastGuidedOrder", "GraphInputs", "graph_inputs", "node_scores"]


@dataclass
class GraphInputs:
    """What the recursion reads of one graph, built once: the propagation matrix as
    sparse CSR, its row sums (for a first-layer bias), the all-pairs distances
    (``None`` above :data:`~.encoding.ALL_PAIRS_MAX_NODES` nodes: rows by Dijkstra),
    and the dense matrix where :func:`~.networks.graph_adjacency` keeps one (up to
    :data:`~maneuver.plugins.learning.gcn.DENSE_MAX_NODES` nodes)."""

    graph: Graph
    adjacency: torch.Tensor
    row_sums: torch.Tensor
    dist: np.ndarray | None
    dense: torch.Tensor | None = None

    def distance_rows(self, current: np.ndarray, dest: np.ndarray) -> tuple[np.ndarray,
                                                                             np.ndarray]:
        """``(dist[current], dist[:, dest].T)``, as :func:`~.encoding.distance_rows`."""
        if self.dist is None:
            return (encoding.distance_rows(self.graph, current),
                    encoding.distance_rows(self.graph, dest, to_targets=True))
        return (np.array(self.dist[current], dtype=np.float64),
                np.array(self.dist[:, dest].T, dtype=np.float64))

    def features(self, current: np.ndarray, dest: np.ndarray,
                 mandatory: np.ndarray) -> np.ndarray:
        """The agnostic encoding ``(B, n, 5)`` of ``B`` sub-instances (bit for bit
        :func:`~.encoding.agnostic_features_batch`)."""
        rows_from, rows_to = self.distance_rows(current, dest)
        return encoding.agnostic_features_batch(current, dest, mandatory, rows_from, rows_to)


_INPUTS: weakref.WeakKeyDictionary[Graph, dict[str, GraphInputs]] = \
    weakref.WeakKeyDictionary()


def graph_inputs(graph: Graph, device: torch.device | str = "cpu") -> GraphInputs:
    """The :class:`GraphInputs` of ``graph`` on ``device`` (cached, weakly keyed)."""
    cached = _INPUTS.setdefault(graph, {})
    key = str(device)
    if key not in cached:
        matrix = graph_adjacency(graph, AGNOSTIC, device)
        with warnings.catch_warnings():  # "sparse CSR support is in beta": used as is
            warnings.simplefilter("ignore", UserWarning)
            csr = (matrix.coalesce() if matrix.is_sparse else matrix).to_sparse_csr()
        row_sums = (matrix.to_dense() if matrix.is_sparse else matrix).sum(dim=1)
        dist = None
        if graph.n <= encoding.ALL_PAIRS_MAX_NODES:
            from maneuver.problems.itinerary.paths.shortest_paths import shortest_paths

            dist = shortest_paths(graph).dist
        cached[key] = GraphInputs(graph, csr, row_sums, dist,
                                  None if matrix.is_sparse else matrix)
    return cached[key]


def _propagate(adjacency: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
    """``adjacency @ h`` for ``h`` ``(B, n, F)``: one product (sparse CSR or dense) on
    ``(n, B * F)`` (a dense ``matmul`` of ``(n, n)`` by ``(B, n, F)`` would run ``B``
    separate products)."""
    batch, n, width = h.shape
    product = torch.mm if adjacency.layout == torch.strided else torch.sparse.mm
    if batch == 1:
        return product(adjacency, h[0]).unsqueeze(0)
    folded = h.transpose(0, 1).reshape(n, batch * width)
    return product(adjacency, folded).reshape(n, batch, width).transpose(0, 1)


def node_scores(module: GcnNetwork, inputs: GraphInputs, features: torch.Tensor,
                rows: torch.Tensor, nodes: torch.Tensor, *,
                dense_hidden: bool = False) -> torch.Tensor:
    """The per-node readout's logits of the pairs ``(rows[i], nodes[i])`` only (``(R,)``)
    for ``features`` ``(B, n, F)``: the network's own layers in its current mode
    (eval for the order; train for Algorithm 3's gradient steps, batch norm and
    dropout included, differentiable).

    The first layer propagates its inputs before its linear map (``(Â X) θ``);
    ``dense_hidden=True`` propagates the hidden layers with the dense matrix (faster
    than CSR for a training batch of many columns; see the module docstring of
    :mod:`.policy_gradient`).
    """
    h = features
    for layer, conv in enumerate(module.convolutions):
        linear = conv.linear
        if layer == 0:  # Â (X θ) = (Â X) θ: propagate the few input columns
            z = torch.matmul(_propagate(inputs.adjacency, h), linear.weight.t())
            if linear.bias is not None:
                z = z + inputs.row_sums[None, :, None] * linear.bias
        elif dense_hidden and inputs.dense is not None:
            z = _propagate(inputs.dense, linear(h))
        else:
            z = _propagate(inputs.adjacency, linear(h))
        if module.norms is not None:
            shape = z.shape
            z = module.norms[layer](z.reshape(-1, shape[-1])).reshape(shape)
        h = torch.relu(z)
    h = module.dropout(h)
    pooled = h.mean(dim=-2)
    chosen = torch.cat([h[rows, nodes], pooled[rows]], dim=-1)
    return module.output(chosen).squeeze(-1)


class FastGuidedOrder:
    """The recursive order of §3.3.2.2 (the same as :meth:`~.networks.GuidedOrder.orders`)
    for a per-node-readout GCN, fast on large graphs (see the module docstring).

    ``module``: a :class:`GcnNetwork` with ``readout="per_node"`` and the node head
    (the training loop passes its live network: the order is computed in eval mode
    and the module's previous mode restored); :meth:`from_model` takes a stack's
    :class:`LoadedModel`.
    """

    def __init__(self, module: GcnNetwork, device: torch.device | str = "cpu") -> None:
        if getattr(module, "readout", None) != "per_node" or getattr(module, "head",
                                                                     None) != "node":
            raise ValueError("FastGuidedOrder serves a per-node readout with a node head "
                             f"({AGNOSTIC!r}); use GuidedOrder for this network")
        self.module = module
        self.device = torch.device(device)

    @classmethod
    def from_model(cls, model: LoadedModel) -> FastGuidedOrder:
        """The fast order of a loaded ``gcn-itinerary-agnostic`` node-head checkpoint."""
        if model.architecture != AGNOSTIC or getattr(model.module, "head", None) != "node":
            raise ModelError(f"the fast GCN order needs a {AGNOSTIC!r} model with a node "
                             f"head; this one is {model.architecture!r}",
                             source=model.location, field="metadata.architecture")
        return cls(model.module, model.device)  # type: ignore[arg-type]

    def logits(self, inputs: GraphInputs, current: np.ndarray, dest: np.ndarray,
               remaining: np.ndarray) -> torch.Tensor:
        """Logits ``(B, n)`` of one step, ``-inf`` outside ``remaining`` (bool ``(B, n)``)."""
        features = torch.from_numpy(inputs.features(current, dest, remaining)).to(self.device)
        rows, nodes = np.nonzero(remaining)
        rows_t = torch.from_numpy(rows).to(self.device)
        nodes_t = torch.from_numpy(nodes).to(self.device)
        scores = node_scores(self.module, inputs, features, rows_t, nodes_t)
        out = torch.full(remaining.shape, float("-inf"), dtype=scores.dtype,
                         device=self.device)
        return out.index_put((rows_t, nodes_t), scores)

    def orders(self, graph: Graph, starts: Sequence[int], dests: Sequence[int],
               mandatory: Sequence[Sequence[int] | np.ndarray]) -> list[np.ndarray]:
        """The order of each mission ``(starts[i], dests[i], mandatory[i])`` on ``graph``
        (node indices); mandatory nodes equal to the start or the destination are
        dropped, as :meth:`~.networks.GuidedOrder.orders` does."""
        inputs = graph_inputs(graph, self.device)

        def step(current: np.ndarray, dest: np.ndarray, remaining: np.ndarray) -> torch.Tensor:
            return self.logits(inputs, current, dest, remaining)

        was_training = self.module.training
        self.module.eval()
        try:
            with torch.no_grad():
                return recursive_orders(graph.n, starts, dests, mandatory, step)
        finally:
            self.module.train(was_training)

    def order(self, graph: Graph, start: int, dest: int,
              mandatory: Sequence[int] | np.ndarray) -> np.ndarray:
        """One mission's order (node indices)."""
        return self.orders(graph, [start], [dest], [mandatory])[0]
