"""Instances as GCN inputs (thesis §3.2.2.1, Eq. 3.8), and the graph-agnostic encoding.

numpy only (no torch): example generators and data checks use it without the
``learn`` extra.  Every encoding is deterministic: the same (sub)instance on the
same graph gives the same array, bit for bit.

A (sub)instance is ``(current, dest, mandatory)`` where ``mandatory`` is a bool
mask of the mandatory nodes still to visit (Lemma 1: a sub-instance of the walk
from ``current``).  The mask is encoded as given: callers pass the REMAINING
mandatory nodes (the recursion of §3.3.2.2 and every example generator do).

Two encodings:

- :func:`thesis_features` (per-graph model): Eq. 3.8 reshaped to ``(n, 3)``, the
  columns *start*, *end*, *mandatory* (:data:`THESIS_FEATURES`);
- :func:`agnostic_features` (graph-agnostic model): the three thesis columns plus
  ``dist(current, v) / scale`` and ``dist(v, dest) / scale``
  (:data:`AGNOSTIC_FEATURES`).  The binary features alone say nothing of distances on
  a graph the model never saw; these two columns carry the geometry a model needs
  to rank mandatory nodes on any graph.  **Scale**: the largest finite value of
  the two rows (the eccentricities of ``current`` and ``dest``), per example.  Why:
  features then lie in ``[0, 1]`` on every graph whatever its size or its unit of
  cost (multiplying every weight by c changes nothing), and the scale needs only
  the two shortest-path rows that the features need anyway, so it works on a graph
  too big for an all-pairs matrix.  (The largest finite distance of the whole graph
  would need all pairs; the mean edge weight leaves features growing with the
  graph's hop diameter.)  An unreachable node gets :data:`UNREACHABLE` (2.0, beyond
  every reachable value).  A scale of 0 (one node, or only zero-cost paths) counts
  as 1.  The value head of the agnostic model predicts costs in units of this scale
  (:func:`agnostic_scale_batch`).

:func:`propagation_weights` gives the edge weights of the agnostic model's weighted
propagation.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse
import scipy.sparse.csgraph

from maneuver.problems.itinerary.model import Graph

THESIS_FEATURES = ("start", "end", "mandatory")
AGNOSTIC_FEATURES = (*THESIS_FEATURES, "dist_from_current", "dist_to_dest")
UNREACHABLE = 2.0

#: Up to this many nodes :func:`distance_rows` reads the all-pairs matrix of
#: ``shortest_paths(graph)`` (computed once per graph and cached); above it, one
#: Dijkstra per requested row (an ``n x n`` matrix of 10k nodes is 800 MB).
ALL_PAIRS_MAX_NODES = 2000


def _check_index(name: str, values: np.ndarray, n: int) -> None:
    if values.size and (values.min() < 0 or values.max() >= n):
        raise ValueError(f"{name}: node index out of range 0..{n - 1}")


def _mask_batch(mandatory: np.ndarray, count: int, n: int) -> np.ndarray:
    mask = np.asarray(mandatory)
    if mask.dtype != np.bool_:
        raise ValueError(f"mandatory must be a bool mask, got dtype {mask.dtype}")
    if mask.shape != (count, n):
        raise ValueError(f"mandatory must have shape ({count}, {n}), got {mask.shape}")
    return mask


def thesis_features(n: int, current: int, dest: int, mandatory_mask: np.ndarray) -> np.ndarray:
    """Eq. 3.8 as an ``(n, 3)`` float32 matrix: row ``j`` is ``(st_j, ed_j, my_j)``.

    ``current`` plays the *start* of the (sub)instance; ``mandatory_mask`` (bool,
    ``(n,)``) marks the mandatory nodes still to visit.
    """
    mask = np.asarray(mandatory_mask)
    if mask.shape != (n,):
        raise ValueError(f"mandatory_mask must have shape ({n},), got {mask.shape}")
    return thesis_features_batch(np.array([current]), np.array([dest]), mask[None])[0]


def thesis_features_batch(current: np.ndarray, dest: np.ndarray,
                          mandatory: np.ndarray) -> np.ndarray:
    """Eq. 3.8 for ``N`` (sub)instances of one graph: ``(N, n, 3)`` float32.

    ``current``, ``dest``: ``(N,)`` node indices; ``mandatory``: bool ``(N, n)``.
    """
    current = np.asarray(current, dtype=np.int64).ravel()
    dest = np.asarray(dest, dtype=np.int64).ravel()
    count = current.size
    if dest.size != count:
        raise ValueError("current and dest must have the same length")
    mask = _mask_batch(mandatory, count, np.asarray(mandatory).shape[-1])
    n = mask.shape[1]
    _check_index("current", current, n)
    _check_index("dest", dest, n)
    out = np.zeros((count, n, 3), dtype=np.float32)
    rows = np.arange(count)
    out[rows, current, 0] = 1.0
    out[rows, dest, 1] = 1.0
    out[:, :, 2] = mask
    return out


def _scaled(dist_from: np.ndarray, dist_to: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                  np.ndarray]:
    """``(dist_from / scale, dist_to / scale, scale)`` row by row (``(N, n)`` inputs)."""
    both = np.concatenate([dist_from, dist_to], axis=1)
    finite = np.where(np.isfinite(both), both, -np.inf)
    scale = finite.max(axis=1) if both.shape[1] else np.zeros(both.shape[0])
    scale = np.where(np.isfinite(scale) & (scale > 0), scale, 1.0)
    parts = []
    for rows in (dist_from, dist_to):
        value = rows / scale[:, None]
        parts.append(np.where(np.isfinite(value), value, UNREACHABLE))
    return parts[0], parts[1], scale


def agnostic_features(current: int, dest: int, mandatory_mask: np.ndarray,
                      dist_from_current: np.ndarray, dist_to_dest: np.ndarray) -> np.ndarray:
    """The graph-agnostic encoding of one (sub)instance: ``(n, 5)`` float32.

    ``dist_from_current[v] = dist(current, v)`` and ``dist_to_dest[v] = dist(v, dest)``
    (``inf`` when unreachable); see the module docstring for the scale.
    """
    return agnostic_features_batch(np.array([current]), np.array([dest]),
                                   np.asarray(mandatory_mask).reshape(1, -1),
                                   np.asarray(dist_from_current, dtype=np.float64)[None],
                                   np.asarray(dist_to_dest, dtype=np.float64)[None])[0]


def agnostic_features_batch(current: np.ndarray, dest: np.ndarray, mandatory: np.ndarray,
                            dist_from_current: np.ndarray,
                            dist_to_dest: np.ndarray) -> np.ndarray:
    """:func:`agnostic_features` of ``N`` (sub)instances of one graph: ``(N, n, 5)``.

    ``dist_from_current``, ``dist_to_dest``: ``(N, n)`` rows (with an all-pairs
    matrix ``dist``: ``dist[current]`` and ``dist[:, dest].T``; see
    :func:`agnostic_features_from_matrix`).
    """
    base = thesis_features_batch(current, dest, mandatory)
    dist_from = np.asarray(dist_from_current, dtype=np.float64)
    dist_to = np.asarray(dist_to_dest, dtype=np.float64)
    if dist_from.shape != base.shape[:2] or dist_to.shape != base.shape[:2]:
        raise ValueError(f"distance rows must have shape {base.shape[:2]}, got "
                         f"{dist_from.shape} and {dist_to.shape}")
    scaled_from, scaled_to, _ = _scaled(dist_from, dist_to)
    return np.concatenate([base, scaled_from[..., None].astype(np.float32),
                           scaled_to[..., None].astype(np.float32)], axis=2)


def agnostic_features_from_matrix(dist: np.ndarray, current: np.ndarray, dest: np.ndarray,
                                  mandatory: np.ndarray) -> np.ndarray:
    """:func:`agnostic_features_batch` reading the rows from an all-pairs ``dist``."""
    current = np.asarray(current, dtype=np.int64).ravel()
    dest = np.asarray(dest, dtype=np.int64).ravel()
    return agnostic_features_batch(current, dest, mandatory, dist[current], dist[:, dest].T)


def agnostic_scale_batch(dist_from_current: np.ndarray, dist_to_dest: np.ndarray) -> np.ndarray:
    """The per-example scale of the agnostic encoding (``(N,)``): the unit in which the
    agnostic value head predicts costs (a target ``value / scale``)."""
    return _scaled(np.atleast_2d(np.asarray(dist_from_current, dtype=np.float64)),
                   np.atleast_2d(np.asarray(dist_to_dest, dtype=np.float64)))[2]


def propagation_weights(weights: np.ndarray) -> np.ndarray:
    """Edge weights of the agnostic model's propagation: ``exp(-w / mean w)``.

    In ``(0, 1]``, unitless (a graph with every cost doubled gives the same weights),
    larger for cheaper edges, so the convolution listens more to near neighbours.
    Every weight 1 when the mean is 0 (or there are no edges).
    """
    weights = np.asarray(weights, dtype=np.float64)
    mean = float(weights.mean()) if weights.size else 0.0
    if mean <= 0.0:
        return np.ones_like(weights)
    return np.exp(-weights / mean)


def distance_rows(graph: Graph, sources: np.ndarray, *,
                  to_targets: bool = False) -> np.ndarray:
    """Shortest-path rows ``dist[s, :]`` for each source, or ``dist[:, t]`` for each
    target (``to_targets=True``), as an ``(len(sources), n)`` float64 array.

    Small graphs read the cached all-pairs matrix; larger ones run one Dijkstra per
    distinct row (on the reversed arcs for ``to_targets`` on a directed graph).
    """
    nodes = np.asarray(sources, dtype=np.int64).ravel()
    _check_index("sources", nodes, graph.n)
    if graph.n <= ALL_PAIRS_MAX_NODES:
        from maneuver.problems.itinerary.paths.shortest_paths import shortest_paths

        dist = shortest_paths(graph).dist
        return np.array(dist[:, nodes].T if to_targets else dist[nodes], dtype=np.float64)
    distinct, inverse = np.unique(nodes, return_inverse=True)
    matrix = graph.adjacency_matrix(weighted=True)
    if to_targets and graph.directed:
        matrix = scipy.sparse.csr_array(matrix.T)
    rows = scipy.sparse.csgraph.dijkstra(matrix, directed=graph.directed, indices=distinct)
    return np.asarray(rows, dtype=np.float64).reshape(distinct.size, graph.n)[inverse]
