"""Labelled graphs: the examples of randomized simulations as the MPNN's training data
(thesis §6.2.4.1, §6.2.5).

Each example's DTNU is encoded as the search's root state
(:func:`~.graph_encoding.encode_dtnu`), and each *active* node (the unscheduled
controllables, then WAIT: ``graph.active_names``) takes the label of its child,
``labels[name]`` for a controllable and ``wait_label`` for WAIT.  An active node
without a label (a child the simulation did not develop, or WAIT when the d-OR node
had none) is masked out of the loss and of the accuracies, and an example without any
labelled node is left out (counted as ``dropped``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from maneuver.problems.dtnu.learning.dataset import Example
from maneuver.problems.dtnu.learning.graph_encoding import GraphArrays, encode_dtnu

__all__ = ["EncodedExamples", "encode_example", "encode_examples"]


@dataclass
class EncodedExamples:
    """Graphs with per-node ``labels`` (float32, 0 where unlabelled) and ``labelled``
    masks (bool: an active node whose child has a label).  ``dropped``: examples left
    out because none of their active nodes has a label."""

    graphs: list[GraphArrays] = field(default_factory=list)
    labels: list[np.ndarray] = field(default_factory=list)
    labelled: list[np.ndarray] = field(default_factory=list)
    dropped: int = 0

    def __len__(self) -> int:
        return len(self.graphs)

    @property
    def nodes(self) -> int:
        """Labelled active nodes in all."""
        return int(sum(int(m.sum()) for m in self.labelled))

    @property
    def ones(self) -> int:
        """Labelled active nodes whose child is R-TDC."""
        return int(sum(float(y[m].sum()) for y, m in zip(self.labels, self.labelled,
                                                         strict=True)))

    def subset(self, index: Sequence[int] | np.ndarray) -> EncodedExamples:
        return EncodedExamples([self.graphs[i] for i in index],
                               [self.labels[i] for i in index],
                               [self.labelled[i] for i in index])

    def split(self, train_fraction: float = 0.8, seed: int = 0,
              ) -> tuple[EncodedExamples, EncodedExamples]:
        """A random ``train_fraction`` / rest split (thesis 25k / 5k, §6.2.6)."""
        if not 0.0 < train_fraction < 1.0:
            raise ValueError(f"train_fraction must lie in (0, 1), got {train_fraction!r}")
        order = np.random.default_rng([seed, 0x5A17]).permutation(len(self))
        cut = round(train_fraction * len(self))
        return self.subset(order[:cut]), self.subset(order[cut:])


def encode_example(example: Example) -> tuple[GraphArrays, np.ndarray, np.ndarray]:
    """The graph of ``example``'s DTNU and its per-node labels and labelled mask."""
    graph = encode_dtnu(example.dtnu)
    labels = np.zeros(graph.n_nodes, dtype=np.float32)
    labelled = np.zeros(graph.n_nodes, dtype=bool)
    positions = np.flatnonzero(graph.active)
    if len(positions) != len(graph.active_names):
        raise ValueError("graph encoding: active mask and active_names disagree")
    for node, name in zip(positions, graph.active_names, strict=True):
        value = example.wait_label if name is None else example.labels.get(name)
        if value is not None:
            labels[node] = float(value)
            labelled[node] = True
    return graph, labels, labelled


def encode_examples(examples: Sequence[Example]) -> EncodedExamples:
    """Every example with at least one labelled active node, encoded (module doc)."""
    encoded = EncodedExamples()
    for example in examples:
        graph, labels, labelled = encode_example(example)
        if not labelled.any():
            encoded.dropped += 1
            continue
        encoded.graphs.append(graph)
        encoded.labels.append(labels)
        encoded.labelled.append(labelled)
    return encoded
