"""Where each node is drawn: the graph's own positions, else a layout made up for it.

A graph read from an edge list has no positions. The picture must still come out (the
itinerary is the point), so the nodes are laid out by ``networkx.spring_layout`` with a
fixed seed, which gives the same picture every time, and the figure says so. The spring
layout is quadratic in pure Python loops: 0.1 s at 200 nodes, 1.6 s at 500 and 6 s at
1000 on the development machine. Above :data:`MAX_SPRING_NODES`, nodes therefore get
a spectral layout instead: the eigenvectors of the two smallest non-zero eigenvalues of
the graph's Laplacian, found by shift-invert Lanczos on the sparse matrix (0.02 s at
2000 nodes, 0.2 s at 20,000, 2.6 s at 10^5; ``networkx.spectral_layout`` took 61 s at
20,000 nodes). It is deterministic too. On a disconnected graph, each component
collapses towards a point, which is ugly but drawn. Should the eigensolver fail, the
nodes go on a circle. GeoJSON needs real coordinates and refuses such a graph
instead (:mod:`.geojson`).
"""

from __future__ import annotations

import numpy as np

from maneuver.problems.itinerary.model import Graph

#: The note the figure carries when the positions are made up, by layout.
SPRING_NOTE = "no node positions in the graph: spring layout (networkx, seed 0)"
SPECTRAL_NOTE = "no node positions in the graph: spectral layout (graph Laplacian)"
CIRCULAR_NOTE = "no node positions in the graph: circular layout (networkx)"
#: Up to this many nodes, the spring layout (above: spectral, see the module docstring).
MAX_SPRING_NODES = 300


def node_positions(graph: Graph) -> tuple[np.ndarray, str | None]:
    """``n x 2`` drawing coordinates and the note to show (``None`` for real ones)."""
    if graph.positions is not None:
        return np.asarray(graph.positions, dtype=float), None
    if graph.n == 0:
        return np.zeros((0, 2)), SPRING_NOTE
    if graph.n > MAX_SPRING_NODES:
        try:
            return spectral_positions(graph), SPECTRAL_NOTE
        except Exception:  # an eigensolver failure must not cost the picture
            return _networkx_layout(graph, "circular"), CIRCULAR_NOTE
    return _networkx_layout(graph, "spring"), SPRING_NOTE


def _networkx_layout(graph: Graph, kind: str) -> np.ndarray:
    import networkx as nx

    shape = nx.Graph()
    shape.add_nodes_from(range(graph.n))
    shape.add_edges_from(zip(graph.edge_tails.tolist(), graph.edge_heads.tolist(),
                             strict=True))
    layout = nx.spring_layout(shape, seed=0) if kind == "spring" else \
        nx.circular_layout(shape)
    return np.array([layout[i] for i in range(graph.n)], dtype=float)


def spectral_positions(graph: Graph) -> np.ndarray:
    """The eigenvectors of the 2nd and 3rd smallest eigenvalues of the Laplacian of the
    undirected shape of ``graph`` (shift-invert just below 0, so the factorisation of
    the singular Laplacian is defined); raises when the eigensolver fails."""
    from scipy.sparse import csgraph
    from scipy.sparse.linalg import eigsh

    adjacency = graph.adjacency_matrix(weighted=False)
    adjacency = (adjacency + adjacency.T).astype(float)
    adjacency.data[:] = 1.0
    laplacian = csgraph.laplacian(adjacency).tocsc()
    values, vectors = eigsh(laplacian, k=3, sigma=-1e-3, which="LM")
    points = vectors[:, np.argsort(values)[1:3]]
    if not np.isfinite(points).all():
        raise ValueError("non-finite spectral layout")
    return np.asarray(points, dtype=float)
