"""What a graph of the itinerary problem may be built from (thesis §3.1).

The thesis' graph ``G = (V, E)`` has non-negative edge weights; a mission file or a
caller's arrays may hold anything.  These checks turn node ids into the plain ``int``
or ``str`` that survive a JSON round trip, weights into finite non-negative floats,
and refuse weights whose path sums could overflow float64, each with the field and
the value at fault.  :class:`~maneuver.problems.itinerary.model.Graph` runs them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from maneuver.errors import InputError

__all__ = ["MAX_TOTAL_WEIGHT", "NodeId", "check_node_id", "check_total_weight",
           "check_weight"]

NodeId = int | str
"""A node id as the user wrote it: JSON ids ``3`` and ``"3"`` are different nodes."""


def check_node_id(node: Any, source: str | None, field_name: str = "nodes") -> NodeId:
    """Return ``node`` as a plain ``int`` or ``str``; anything else is an error.

    Only ints and strings survive a JSON round trip unchanged, so they are the only
    ids a mission file can name.  ``bool`` is refused although it is an ``int``:
    ``True`` would silently be node ``1``.
    """
    if isinstance(node, bool):
        raise InputError("a node id must be an integer or a string, not a boolean",
                         source=source, field=field_name, value=node)
    if isinstance(node, int | np.integer):
        return int(node)
    if isinstance(node, str):
        return node
    raise InputError(
        "a node id must be an integer or a string (relabel the graph first, e.g. with "
        "networkx.convert_node_labels_to_integers)",
        source=source, field=field_name, value=node)


def check_weight(weight: Any, edge: tuple[Any, Any], source: str | None) -> float:
    """Return ``weight`` as a float; refuse bools, strings, non-finite and negatives."""
    if isinstance(weight, bool) or not isinstance(weight, int | float | np.integer | np.floating):
        raise InputError(f"edge {edge[0]!r}-{edge[1]!r}: weight must be a number",
                         source=source, field="weight", value=weight)
    try:
        value = float(weight)
    except OverflowError:
        value = math.inf
    if not math.isfinite(value) or value < 0:
        raise InputError(f"edge {edge[0]!r}-{edge[1]!r}: weight must be finite and >= 0",
                         source=source, field="weight", value=weight)
    return value


#: The edge weights of a graph (parallel edges reduced to the cheapest) may sum to at
#: most this: every walk a solver builds is a concatenation of at most ``|M| + 1``
#: simple paths, so its cost, and every sum a solver forms, stays finite in float64
#: (above it ``1e308 + 1e308 = inf`` would make a reachable node look unreachable).
MAX_TOTAL_WEIGHT = 1e300


def check_total_weight(weights: np.ndarray, ids: Sequence[NodeId], tails: np.ndarray,
                       heads: np.ndarray, source: str | None) -> None:
    """Refuse weights whose path sums could overflow (scaled sum: no overflow here)."""
    if not weights.size:
        return
    scaled = float(np.sum(weights / MAX_TOTAL_WEIGHT))
    if scaled <= 1.0:
        return
    k = int(np.argmax(weights))
    edge = (ids[tails[k]], ids[heads[k]])
    raise InputError(
        f"the edge weights sum to {scaled:.4g} times the limit {MAX_TOTAL_WEIGHT:g} "
        f"that keeps every path cost finite (largest weight: edge "
        f"{edge[0]!r}-{edge[1]!r}); rescale the weights",
        source=source, field="weight", value=float(weights[k]))
