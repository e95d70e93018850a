"""The examples an itinerary GCN trains on, as the network's inputs (thesis §3.2.3.3,
§3.3.2.1, §4.2): which examples each head keeps, their batches, the loss and the
evaluation passes.

Why a module of its own: the training loop (:mod:`.training`), the value model of
value iteration (:mod:`.value_model`) and the report by ``|M|`` all read the same
batches, so they must be encoded, masked and scored in one place.

- ``"next"``: cross-entropy (Eq. 3.10) over the logits masked to the REMAINING
  mandatory nodes; ``"first"``: masked to the out-neighbours of ``current``;
- ``"value"``: mean squared error on the cost divided by the example's unit (the
  per-graph normaliser, or the agnostic encoding's per-example scale).

An example with fewer than two allowed choices is left out (its loss is exactly 0 and
the recursive order takes it without the network).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TextIO

import numpy as np
import torch

from maneuver.errors import InputError
from maneuver.plugins.learning.gcn import block_diagonal, masked_log_softmax, pad_by_graph
from maneuver.problems.itinerary.learning import encoding
from maneuver.problems.itinerary.learning.examples import ExampleSet
from maneuver.problems.itinerary.learning.networks import PER_GRAPH, graph_adjacency
from maneuver.problems.itinerary.model import Graph

__all__ = ["EVAL_BATCH", "PROGRESS_SECONDS", "EncodedBatch", "Parts", "TrainingExamples",
           "accuracy_by_size", "batch_inputs", "encode_states", "evaluate_examples",
           "example_loss", "network_outputs", "running_note", "select_examples"]

#: Batch size of the validation passes (no gradients: memory is the only limit).
EVAL_BATCH = 1024
#: A progress line of a pass (training or validation) goes to a log at most this often.
PROGRESS_SECONDS = 10.0

Parts = Sequence[tuple[Graph, ExampleSet]]


# -- encoding a batch ------------------------------------------------------------------

@dataclass
class EncodedBatch:
    """The network inputs of ``B`` examples and what the loss needs.

    ``features`` ``(B, n, F)`` with one shared ``adjacency`` (one graph), or ``(N, F)``
    with the block-diagonal ``adjacency`` and ``graph_index`` (several graphs: one
    block per example).  ``scale`` (``(B,)`` float64) is the per-example value unit of
    the agnostic encoding, ``None`` for the thesis encoding.
    """

    features: torch.Tensor
    adjacency: torch.Tensor
    graph_index: torch.Tensor | None
    count: int
    scale: np.ndarray | None


def encode_states(architecture: str, graphs: Sequence[Graph], owner: np.ndarray,
                  current: np.ndarray, dest: np.ndarray, mandatory: Sequence[np.ndarray],
                  device: torch.device) -> EncodedBatch:
    """Encode ``B`` (sub)instances; ``owner[i]`` indexes ``graphs``, ``mandatory[i]``
    is the bool mask of example ``i`` (its graph's ``n`` entries)."""
    count = int(owner.size)
    distinct = np.unique(owner)
    if distinct.size == 1:
        graph = graphs[int(distinct[0])]
        masks = np.stack(mandatory) if count else np.zeros((0, graph.n), bool)
        if architecture == PER_GRAPH:
            features, scale = encoding.thesis_features_batch(current, dest, masks), None
        else:
            rows_from = encoding.distance_rows(graph, current)
            rows_to = encoding.distance_rows(graph, dest, to_targets=True)
            features = encoding.agnostic_features_batch(current, dest, masks, rows_from,
                                                        rows_to)
            scale = encoding.agnostic_scale_batch(rows_from, rows_to)
        return EncodedBatch(torch.from_numpy(features).to(device),
                            graph_adjacency(graph, architecture, device), None, count, scale)
    if architecture == PER_GRAPH:
        raise ValueError(f"a {PER_GRAPH!r} batch must come from one graph")
    blocks, matrices, scales = [], [], np.empty(count)
    for g in distinct.tolist():
        rows = np.flatnonzero(owner == g)
        graph = graphs[g]
        rows_from = encoding.distance_rows(graph, current[rows])
        rows_to = encoding.distance_rows(graph, dest[rows], to_targets=True)
        masks = np.stack([mandatory[i] for i in rows])
        feats = encoding.agnostic_features_batch(current[rows], dest[rows], masks,
                                                 rows_from, rows_to)
        scales[rows] = encoding.agnostic_scale_batch(rows_from, rows_to)
        for position, i in enumerate(rows.tolist()):
            blocks.append((i, feats[position]))
    blocks.sort(key=lambda item: item[0])
    for i in range(count):
        matrices.append(graph_adjacency(graphs[int(owner[i])], architecture, device))
    adjacency, graph_index = block_diagonal(matrices)
    features = torch.from_numpy(np.concatenate([f for _, f in blocks])).to(device)
    return EncodedBatch(features, adjacency, graph_index.to(device), count, scales)


def network_outputs(module: torch.nn.Module,
                    batch: EncodedBatch) -> tuple[torch.Tensor, torch.Tensor | None]:
    """``(logits (B, n_max) or values (B,), real-node mask (B, n_max) or None)``."""
    out = module(batch.features, batch.adjacency, batch.graph_index,
                 batch.count if batch.graph_index is not None else None)
    if batch.graph_index is None or getattr(module, "head", "node") == "value":
        return out, None
    return pad_by_graph(out, batch.graph_index, batch.count)


# -- the data a run trains on ----------------------------------------------------------

@dataclass
class TrainingExamples:
    """Examples of one side (training or validation), kept for the chosen head."""

    graphs: list[Graph]
    owner: np.ndarray  # (N,) index into graphs
    row: np.ndarray  # (N,) row in sets[owner]
    sets: list[ExampleSet]
    dropped: int = 0

    def __len__(self) -> int:
        return int(self.owner.size)


def _allowed(head: str, graph: Graph, examples: ExampleSet, rows: np.ndarray) -> np.ndarray:
    """Bool ``(len(rows), n)``: the choices the node head may pick for each example."""
    if head == "next":
        return np.asarray(examples.mandatory[rows])
    out = np.zeros((rows.size, graph.n), bool)
    for k, u in enumerate(examples.current[rows].tolist()):
        out[k, np.asarray(graph.neighbours(u), dtype=np.int64)] = True
    return out


def _labels(head: str, examples: ExampleSet) -> np.ndarray:
    return examples.next_mandatory if head == "next" else examples.first_step


def select_examples(head: str, parts: Parts) -> TrainingExamples:
    graphs, sets, owners, rows, dropped = [], [], [], [], 0
    for g, (graph, examples) in enumerate(parts):
        if examples.n != graph.n or examples.graph_fingerprint != graph.fingerprint():
            raise InputError(f"the examples were made on another graph "
                             f"({examples.graph_fingerprint[:12]}, this graph is "
                             f"{graph.fingerprint()[:12]})", field="graph_fingerprint")
        index = np.arange(len(examples))
        if head == "value":
            keep = np.isfinite(examples.value)
        else:
            labels = _labels(head, examples)
            keep = labels >= 0
            if keep.any():
                allowed = _allowed(head, graph, examples, index[keep])
                ok = allowed.sum(axis=1) >= 2
                ok &= allowed[np.arange(ok.size), labels[keep]]
                keep[np.flatnonzero(keep)[~ok]] = False
        dropped += int((~keep).sum())
        graphs.append(graph)
        sets.append(examples)
        owners.append(np.full(int(keep.sum()), g, np.int64))
        rows.append(index[keep])
    return TrainingExamples(graphs, np.concatenate(owners), np.concatenate(rows), sets, dropped)


# -- batches, loss, evaluation -------------------------------------------------------

def batch_inputs(data: TrainingExamples, index: np.ndarray, architecture: str, head: str,
                 device: torch.device) -> tuple[EncodedBatch, np.ndarray, np.ndarray]:
    """Encoded batch, the choice mask (``(B, n_max)``, node heads) and the labels or
    raw values."""
    owner, row = data.owner[index], data.row[index]
    current = np.empty(index.size, np.int64)
    dest = np.empty(index.size, np.int64)
    masks: list[np.ndarray] = [None] * index.size  # type: ignore[list-item]
    labels = np.empty(index.size, np.float64 if head == "value" else np.int64)
    n_max = max(data.graphs[g].n for g in np.unique(owner).tolist())
    allowed = np.zeros((index.size, n_max), bool)
    for g in np.unique(owner).tolist():
        at = np.flatnonzero(owner == g)
        examples, rows = data.sets[g], row[at]
        current[at] = examples.current[rows]
        dest[at] = examples.dest[rows]
        for k, i in enumerate(at.tolist()):
            masks[i] = examples.mandatory[rows[k]]
        if head == "value":
            labels[at] = examples.value[rows]
        else:
            labels[at] = _labels(head, examples)[rows]
            allowed[at, :data.graphs[g].n] = _allowed(head, data.graphs[g], examples, rows)
    batch = encode_states(architecture, data.graphs, owner, current, dest, masks, device)
    return batch, allowed, labels


def example_loss(module: torch.nn.Module, batch: EncodedBatch, allowed: np.ndarray,
                 labels: np.ndarray, head: str, value_scale: float | None,
                 device: torch.device) -> tuple[torch.Tensor, torch.Tensor | None]:
    """``(mean loss, correct (B,) bool or None)`` of one batch."""
    out, _ = network_outputs(module, batch)
    if head == "value":
        unit = batch.scale if batch.scale is not None else np.full(labels.size, value_scale)
        target = torch.from_numpy(labels / unit).to(device=device, dtype=out.dtype)
        return torch.mean((out - target) ** 2), None
    mask = torch.from_numpy(allowed[:, :out.shape[1]]).to(device)
    log_p = masked_log_softmax(out, mask)
    target = torch.from_numpy(labels).to(device)
    loss = -log_p.gather(1, target[:, None]).squeeze(1).mean()
    correct = log_p.argmax(dim=1) == target
    return loss, correct


def running_note(total: float, right: int, seen: int, head: str) -> str:
    """The progress note of a pass: mean loss (and accuracy) of the batches so far."""
    if not seen:
        return ""
    note = f"loss {total / seen:.4f}"
    return note if head == "value" else f"{note}, accuracy {right / seen:.1%}"


def evaluate_examples(module: torch.nn.Module, data: TrainingExamples, architecture: str,
                      head: str, value_scale: float | None, device: torch.device,
                      hits: list[np.ndarray] | None = None, *, label: str | None = None,
                      stream: TextIO | None = None) -> tuple[float, float]:
    """Mean loss and accuracy (``nan`` for values) over ``data``, eval mode; ``hits``
    (node heads) receives the per-example correctness, batch by batch; ``label``: a
    progress line of that name on ``stream`` (stderr)."""
    if not len(data):
        return math.nan, math.nan
    from maneuver.progress import Progress

    module.eval()
    total, right = 0.0, 0
    bar = Progress(math.ceil(len(data) / EVAL_BATCH), label or "", stream=stream,
                   enabled=label is not None, min_interval=PROGRESS_SECONDS)
    with torch.no_grad():
        for start in range(0, len(data), EVAL_BATCH):
            index = np.arange(start, min(start + EVAL_BATCH, len(data)))
            batch, allowed, labels = batch_inputs(data, index, architecture, head, device)
            loss, correct = example_loss(module, batch, allowed, labels, head, value_scale,
                                         device)
            total += float(loss) * index.size
            if correct is not None:
                right += int(correct.sum())
                if hits is not None:
                    hits.append(correct.cpu().numpy())
            bar.advance(note=running_note(total, right, int(index[-1]) + 1, head))
    bar.close()
    accuracy = math.nan if head == "value" else right / len(data)
    return total / len(data), accuracy


def accuracy_by_size(module: torch.nn.Module, data: TrainingExamples, architecture: str,
                     head: str, device: torch.device, *, label: str | None = None,
                     stream: TextIO | None = None) -> dict[int, tuple[int, float]]:
    """``|M| -> (examples, accuracy)`` of a node head over ``data`` (``|M|``: the
    remaining mandatory nodes of the example): where the network is right and where
    not, since backwards A* data is dominated by small ``|M|``."""
    hits: list[np.ndarray] = []
    evaluate_examples(module, data, architecture, head, None, device, hits, label=label,
                      stream=stream)
    if not hits:
        return {}
    correct = np.concatenate(hits)
    by_example = np.empty(len(data), np.int64)
    for g, examples in enumerate(data.sets):
        at = np.flatnonzero(data.owner == g)
        by_example[at] = examples.mandatory[data.row[at]].sum(axis=1)
    return {int(k): (int((by_example == k).sum()), float(correct[by_example == k].mean()))
            for k in np.unique(by_example).tolist()}
