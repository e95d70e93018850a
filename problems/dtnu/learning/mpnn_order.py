"""The child order of MPNN-TS-X (thesis §6.2.4 last paragraph, §6.2.6).

At a d-OR node no deeper than ``max_depth`` (the X of MPNN-TS-X; thesis MPNN-TS:
15), the node's DTNU is encoded (:mod:`.graph_encoding`), the MPNN predicts for
each active node the probability that its child is R-TDC, and the children are
visited by decreasing probability: scheduling ``a`` by the probability of ``a``'s
node, the wait by the WAIT node's; ties keep the progress-first order of
``dtnu/ts`` (:func:`~maneuver.problems.dtnu.solvers.ordering.order_progress_first`),
which is also the whole order below ``max_depth``.  The order never changes what is
proved (the search explores every child unless a truth check cuts it, and every
strategy is still validated): it returns a permutation of ``view.actions``.

**Depth.**  The root d-OR node has depth 1; a d-OR node reached from a d-OR node of
depth ``k`` through one decision — scheduling a controllable (its DTNU child), or
waiting (WAIT → w-OR → AND → DTNU child) — has depth ``k + 1``: the depth is the
number of d-OR nodes on the path from the root, the thesis' "``X``-th d-OR node
depth-wise".  The search does not pass depths to child orders, so the prepared
order tracks them: it records the depth of the schedule children of each node it
orders (their states are the next d-OR nodes' states) and of its wait (the states
after a wait are at ``t + Δ`` with a subset of what was left to place); a node it
cannot trace back is deeper than ``max_depth``.  Guidance only needs the depth to
decide where to stop; a mistake there costs time, never soundness.

**Cost.**  One forward pass per guided d-OR node (batch of one graph, with
``threads`` torch threads: 1 is much faster on small graphs); predictions are cached
by the graph's digest, so a sub-DTNU met again (the same remaining problem at
another time, the widened search that reuses the prepared order) costs an encoding,
not a forward pass.  The counters (:meth:`MpnnNodeOrder.stats`) say how many nodes
were guided, how many passes ran and the seconds spent encoding and inferring; the
component keeps the last prepared order (:attr:`MpnnChildOrder.last`) so that a
caller can read them after a solve.

This module imports torch (through :mod:`.networks`) at the top: the plugin names it
by a lazy reference, so only a stack that uses it imports it.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from maneuver.errors import ModelError
from maneuver.plugins.learning.models import LoadedModel
from maneuver.problems.dtnu.learning.graph_encoding import GraphArrays, encode_view
from maneuver.problems.dtnu.learning.networks import ARCHITECTURE, probabilities
from maneuver.problems.dtnu.learning.specs import child_order_specs
from maneuver.problems.dtnu.solvers.ordering import (
    Action,
    DecisionView,
    NodeOrder,
    order_progress_first,
)
from maneuver.problems.dtnu.solvers.state import CompiledDtnu, DtnuState

__all__ = ["MpnnChildOrder", "MpnnNodeOrder", "MpnnOrderOptions", "child_order_specs",
           "mpnn_order"]

#: The most ``max_depth`` a stack may ask for (deeper than any search goes).
MAX_DEPTH = 1_000_000


@dataclass(frozen=True)
class MpnnOrderOptions:
    """Options of ``mpnn_order`` (``[child_order]`` of a DTNU stack).

    - ``max_depth``: guide the d-OR nodes of depth ``1..max_depth`` (the X of
      MPNN-TS-X; 0 guides none: plain progress-first order);
    - ``threads``: torch threads during a forward pass (restored after; 0: leave
      torch's setting alone);
    - ``cache_size``: predictions kept per solve (the cache is emptied when full).
    """

    max_depth: int = 15
    threads: int = 1
    cache_size: int = 100_000

    def __post_init__(self) -> None:
        for name, low, high in (("max_depth", 0, MAX_DEPTH), ("threads", 0, 1024),
                                ("cache_size", 0, 10_000_000)):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool):
                raise ValueError(f"{name} must be an integer, got {value!r}")
            if not low <= value <= high:
                raise ValueError(f"{name} must be in {low}..{high}, got {value}")


class MpnnNodeOrder:
    """The order prepared for one DTNU (a :class:`NodeOrder`), with its counters."""

    def __init__(self, compiled: CompiledDtnu, model: LoadedModel,
                 options: MpnnOrderOptions) -> None:
        self.compiled = compiled
        self.model = model
        self.options = options
        self._child_depth: dict[DtnuState, int] = {}
        self._wait_depth: dict[int, list[tuple[frozenset[int], frozenset[int], int]]] = {}
        self._cache: dict[bytes, np.ndarray] = {}
        self.calls = 0
        self.guided = 0
        self.forwards = 0
        self.cache_hits = 0
        self.deepest_guided = 0
        self.encoding_seconds = 0.0
        self.inference_seconds = 0.0

    def stats(self) -> dict[str, Any]:
        """What the guidance did and cost in this solve."""
        return {"mpnn_max_depth": self.options.max_depth, "mpnn_d_or_nodes": self.calls,
                "mpnn_guided_nodes": self.guided, "mpnn_forward_passes": self.forwards,
                "mpnn_cache_hits": self.cache_hits, "mpnn_deepest_guided": self.deepest_guided,
                "mpnn_encoding_seconds": self.encoding_seconds,
                "mpnn_inference_seconds": self.inference_seconds}

    # -- depth bookkeeping ------------------------------------------------------------

    def depth(self, state: DtnuState) -> int:
        """The d-OR depth of ``state`` (``max_depth + 1`` when it cannot be traced)."""
        compiled = self.compiled
        if (state.time == compiled.start_time
                and len(state.unscheduled) == compiled.n_controllables
                and len(state.waiting) == compiled.n_timepoints - compiled.n_controllables):
            return 1
        known = self._child_depth.get(state)
        if known is not None:
            return known
        for unscheduled, waiting, depth in reversed(self._wait_depth.get(state.time, ())):
            if state.unscheduled <= unscheduled and state.waiting <= waiting:
                return depth
        return self.options.max_depth + 1

    def _record_children(self, view: DecisionView, depth: int) -> None:
        child_depth = depth + 1
        for option in view.options:
            if not option.child.dead:
                known = self._child_depth.get(option.child)
                if known is None or child_depth < known:
                    self._child_depth[option.child] = child_depth
        if view.wait is not None and view.wait.duration is not None:
            units = view.wait.duration * self.compiled.scale
            end = view.state.time + int(units)
            self._wait_depth.setdefault(end, []).append(
                (view.state.unscheduled, view.state.waiting, child_depth))

    # -- prediction -------------------------------------------------------------------

    def predict(self, view: DecisionView) -> tuple[GraphArrays, np.ndarray]:
        """The graph of the node and its active nodes' probabilities (cached)."""
        started = time.perf_counter()
        graph = encode_view(view)
        key = graph.key()
        self.encoding_seconds += time.perf_counter() - started
        cached = self._cache.get(key)
        if cached is not None:
            self.cache_hits += 1
            return graph, cached
        started = time.perf_counter()
        threads = self.options.threads or None
        (values,) = probabilities(self.model, [graph], threads=threads)
        self.inference_seconds += time.perf_counter() - started
        self.forwards += 1
        if self.options.cache_size:
            if len(self._cache) >= self.options.cache_size:
                self._cache.clear()
            self._cache[key] = values
        return graph, values

    def __call__(self, view: DecisionView) -> Sequence[Action]:
        self.calls += 1
        depth = self.depth(view.state)
        max_depth = self.options.max_depth
        if depth < max_depth:
            self._record_children(view, depth)
        fallback = order_progress_first(view)
        if depth > max_depth or len(view.actions) < 2:
            return fallback
        graph, values = self.predict(view)
        self.guided += 1
        self.deepest_guided = max(self.deepest_guided, depth)
        probability = dict(zip(graph.active_names, values.tolist(), strict=True))
        rank = {id(action): position for position, action in enumerate(fallback)}

        def key(action: Action) -> tuple[float, int]:
            name = None if action.kind == "wait" else action.timepoint
            return (-probability.get(name, 0.0), rank[id(action)])

        return sorted(fallback, key=key)


class MpnnChildOrder:
    """The ``mpnn_order`` component: ``prepare(compiled)`` gives a :class:`MpnnNodeOrder`
    (a :class:`~maneuver.problems.dtnu.solvers.ordering.ChildOrder`)."""

    name = "mpnn_order"

    def __init__(self, options: MpnnOrderOptions, model: LoadedModel) -> None:
        architecture = getattr(model, "architecture", None)
        if architecture != ARCHITECTURE:
            raise ModelError(f"mpnn_order takes an {ARCHITECTURE!r} model, not "
                             f"{architecture!r}", source=getattr(model, "location", None),
                             field="metadata.architecture")
        self.options = options
        self.model = model
        #: The order prepared last (its :meth:`MpnnNodeOrder.stats` after a solve).
        self.last: MpnnNodeOrder | None = None

    def prepare(self, compiled: CompiledDtnu) -> NodeOrder:
        self.last = MpnnNodeOrder(compiled, self.model, self.options)
        return self.last


def mpnn_order(options: MpnnOrderOptions, model: LoadedModel) -> MpnnChildOrder:
    """Factory of the ``mpnn_order`` heuristic (``uses_model``: the stack's model)."""
    return MpnnChildOrder(options, model)
