"""Policy-gradient training of the GCN with 2-opt (thesis §4.3.2, Algorithm 3).

The loop, until a budget of instances or seconds runs out:

1. draw a uniform instance ``(start, dest, M)`` on the training graph (start, dest and
   ``M`` uniform, ``|M|`` uniform in ``mandatory``:
   :func:`~maneuver.problems.itinerary.generators.uniform_instances`);
2. ``M_GCN``: the recursive GCN order (§3.3.2.2, :class:`~.fast_order.FastGuidedOrder`);
   ``M_rand``: a shuffle of ``M``;
3. improve both with 2-opt (``improve(costs, order) -> order`` on the terminal matrix,
   injectable; default :func:`converged_two_opt`, 2-opt with ``O(1)`` move prices)
   and keep the cheaper converged order (a tie keeps random's, as line 11 of
   Algorithm 3: GCN's is kept only when strictly cheaper);
4. decompose it into (sub-instance, next node) pairs: ``(start, dest, M) -> m_1``,
   ``(m_1, dest, M - {m_1}) -> m_2``, ...; append them to a FIFO window (default 50k
   pairs, the oldest dropped);
5. ``C_t(|M|) = steps_per_node * |M|`` Adam steps (thesis: 10 |M|), each on a batch
   drawn uniformly from the window: cross-entropy (Eq. 3.10) over the remaining
   mandatory nodes, the choice the recursive order makes.

The last pair of an order (one node left) is not added: its loss is exactly 0 and the
recursion takes it without the network (as :mod:`.training` leaves out one-choice
examples), so it would only dilute the batches.

**Architecture**: the graph-agnostic GCN (``gcn-itinerary-agnostic``, per-node
readout).  The per-graph flatten readout maps the ``(n, width)`` embedding to ``n``
logits: on 1000 nodes with width 100 that is a ``100000 x 1000`` layer, 100M weights
(400 MB, its Adam state 800 MB more), and one product of it per sample of every
batch, against about 40k weights for the whole agnostic network, whose cost grows
only with the graph's edges.  The checkpoint is an ordinary agnostic one: it loads
in the ``gcn_order`` heuristic (and serves other graphs too).

**Cost**: both the order and the training steps run the network's own layers through
:func:`~.fast_order.node_scores` (first layer propagated before its linear map, the
readout only on the allowed nodes); the training batches propagate the hidden layers
with the dense matrix on graphs up to 2048 nodes (measured on one CPU thread, 1000
nodes, 6400 columns: dense 0.10 s, CSR 0.26 s, COO 0.19 s per product) and CSR
above.  One step is far more work than one order: measured on one CPU thread, 1000
nodes, width 100, depth 3, 0.18 s a step of batch 16 and 0.8 s of batch 64, so
``C_t = 10 |M|`` (5000 steps after an instance of 500) is about an hour per instance
at the thesis' batch 64: a GPU's work (the thesis trained one week on a P100).  On a
CPU use a much smaller ``steps_per_node`` (0.1 with batch 16: about 2.6 instances a
minute with ``|M|`` 300-700).

**Files**, beside the checkpoint ``model.pt``: ``model.resume.pt`` (model, Adam,
counters, history, RNG states, pending steps of an instance whose training was cut;
:func:`~maneuver.plugins.learning.resume.save_resume`), ``model.window.npz`` (the
window as plain arrays, masks bit-packed; read with ``allow_pickle=False``) and
``model.curves.png``.  They are written every ``save_every`` instances, at the end,
and on an interruption (``KeyboardInterrupt`` keeps what was done, then is raised
again); ``resume=True`` continues exactly where the files stop.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import torch

from maneuver.errors import InputError
from maneuver.plugins.learning.atomic import write_atomically
from maneuver.plugins.learning.checkpoints import training_summary
from maneuver.plugins.learning.devices import resolve_device
from maneuver.plugins.learning.resume import (
    curves_path,
    load_resume,
    resume_path,
    save_resume,
)
from maneuver.problems.itinerary.learning import encoding
from maneuver.problems.itinerary.learning.fast_order import (
    FastGuidedOrder,
    graph_inputs,
    node_scores,
)
from maneuver.problems.itinerary.learning.models import (
    AGNOSTIC,
    build_itinerary_gcn,
    default_hyperparameters,
    save_itinerary_checkpoint,
)
from maneuver.problems.itinerary.model import Graph

__all__ = ["RESUME_FORMAT", "Improve", "PairWindow", "PolicyGradientConfig",
           "PolicyGradientReport", "decompose", "steps_for", "train_policy_gradient",
           "window_path"]

RESUME_FORMAT = "maneuver-itinerary-policy-gradient-resume"
RESUME_VERSION = 1
WINDOW_FORMAT = "maneuver-itinerary-pg-window"

#: ``improve(costs, order) -> order``: a local search on the terminal matrix
#: (terminal 0 the start, ``k + 1`` the destination, ``order`` a permutation of 1..k).
Improve = Callable[[np.ndarray, Sequence[int]], Sequence[int]]


def window_path(checkpoint: str | os.PathLike[str]) -> Path:
    """The window file of ``checkpoint``: ``model.pt`` -> ``model.window.npz``."""
    path = Path(checkpoint)
    return path.with_name(f"{path.stem}.window.npz")


def steps_for(mandatory: int, steps_per_node: float) -> int:
    """``C_t(|M|)``: gradient steps after an instance of ``mandatory`` nodes (at least 1)."""
    return max(1, round(steps_per_node * mandatory))


def converged_two_opt(costs: np.ndarray, order: Sequence[int]) -> tuple[int, ...]:
    """The thesis' 2-opt (Algorithm 8) run to convergence, with moves priced in
    ``O(1)`` and neighbour lists (:func:`~maneuver.problems.itinerary.solvers.
    local_search.two_opt_descent`, no or-opt, no kicks)."""
    from maneuver.problems.itinerary.solvers.local_search import (
        LocalSearchSettings,
        two_opt_descent,
    )

    settings = LocalSearchSettings(or_opt=False, max_kicks=0)
    return two_opt_descent(costs, order, settings=settings).order


def _default_improve() -> Improve:
    return converged_two_opt


# -- the window ------------------------------------------------------------------------

class PairWindow:
    """A FIFO window of (sub-instance, next node) pairs of one graph: a ring buffer
    of ``capacity`` pairs (``current``, ``dest``, ``label`` and the remaining mask,
    bit-packed: 125 bytes a pair on 1000 nodes).  ``added`` counts every pair ever
    added; ``head`` is the slot of the next write (the oldest pair once full)."""

    def __init__(self, capacity: int, n: int) -> None:
        if capacity < 1 or n < 1:
            raise ValueError("capacity and n must be >= 1")
        self.capacity, self.n = int(capacity), int(n)
        self.current = np.zeros(capacity, np.int32)
        self.dest = np.zeros(capacity, np.int32)
        self.label = np.zeros(capacity, np.int32)
        self.masks = np.zeros((capacity, (n + 7) // 8), np.uint8)
        self.size = 0
        self.head = 0
        self.added = 0

    def __len__(self) -> int:
        return self.size

    def add(self, current: np.ndarray, dest: np.ndarray, masks: np.ndarray,
            labels: np.ndarray) -> None:
        """Append pairs (bool ``masks`` ``(P, n)``), dropping the oldest when full."""
        count = int(np.asarray(labels).size)
        if count == 0:
            return
        keep = slice(max(0, count - self.capacity), count)  # more than fits: the last
        packed = np.packbits(np.asarray(masks, dtype=bool)[keep], axis=1)
        slots = (self.head + np.arange(packed.shape[0])) % self.capacity
        self.current[slots] = np.asarray(current)[keep]
        self.dest[slots] = np.asarray(dest)[keep]
        self.label[slots] = np.asarray(labels)[keep]
        self.masks[slots] = packed
        self.head = int((self.head + packed.shape[0]) % self.capacity)
        self.added += count
        self.size = min(self.capacity, self.size + count)

    def oldest_first(self) -> np.ndarray:
        """Slots of the pairs held, oldest first."""
        if self.size < self.capacity:
            return np.arange(self.size)
        return (self.head + np.arange(self.capacity)) % self.capacity

    def pairs(self, slots: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                np.ndarray]:
        """``(current, dest, masks bool (B, n), labels)`` of the pairs at ``slots``."""
        masks = np.unpackbits(self.masks[slots], axis=1, count=self.n).astype(bool)
        return (self.current[slots].astype(np.int64), self.dest[slots].astype(np.int64),
                masks, self.label[slots].astype(np.int64))

    def sample(self, rng: np.random.Generator, batch: int) -> np.ndarray:
        """Slots of a uniform batch (without replacement; all pairs when fewer)."""
        if self.size <= batch:
            return np.arange(self.size)
        return rng.choice(self.size, size=batch, replace=False)

    def save(self, path: Path) -> Path:
        """Write the window (held pairs, oldest first) as plain arrays, atomically."""
        slots = self.oldest_first()

        def write(stream: Any) -> None:
            np.savez(stream, format=np.array(WINDOW_FORMAT),
                     capacity=np.int64(self.capacity), n=np.int64(self.n),
                     added=np.int64(self.added), current=self.current[slots],
                     dest=self.dest[slots], label=self.label[slots],
                     masks=self.masks[slots])

        return write_atomically(path, write)

    @classmethod
    def load(cls, path: Path, *, capacity: int, n: int) -> PairWindow:
        """Read a window written by :meth:`save` (``allow_pickle=False``), checked
        against the run's ``capacity`` and the graph's ``n``."""
        source = str(path)
        if not path.is_file():
            raise InputError("no window file beside the resume file", source=source)
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {key: data[key] for key in data.files}
        except Exception as exc:  # any unreadable file is one message
            text = " ".join(str(exc).split())[:200]
            raise InputError(f"not a readable window file ({text})", source=source) from None
        if str(arrays.get("format", "")) != WINDOW_FORMAT:
            raise InputError("not a policy-gradient window file", source=source,
                             field="format")
        for key, expected in (("capacity", capacity), ("n", n)):
            if int(arrays[key]) != expected:
                raise InputError(f"the window was written with {key} {int(arrays[key])}, "
                                 f"this run has {expected}", source=source, field=key)
        count = int(arrays["label"].size)
        if count > capacity or arrays["masks"].shape != (count, (n + 7) // 8):
            raise InputError("the window's arrays do not fit its capacity and graph",
                             source=source, field="masks")
        window = cls(capacity, n)
        window.current[:count] = arrays["current"]
        window.dest[:count] = arrays["dest"]
        window.label[:count] = arrays["label"]
        window.masks[:count] = arrays["masks"]
        window.size, window.head = count, count % capacity
        window.added = int(arrays["added"])
        return window


def decompose(start: int, dest: int, order: np.ndarray,
              n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The (sub-instance, next node) pairs of ``order`` (node indices) from ``start``:
    pair ``i`` is ``(order[i-1] or start, dest, order[i:]) -> order[i]``; the last
    (one choice) is left out.  Returns ``(current, dest, masks (P, n), labels)``."""
    order = np.asarray(order, dtype=np.int64)
    count = max(0, order.size - 1)
    current = np.concatenate([[start], order[:-1]])[:count].astype(np.int64)
    masks = np.zeros((count, n), dtype=bool)
    for i in range(count):
        masks[i, order[i:]] = True
    return current, np.full(count, dest, np.int64), masks, order[:count].copy()


# -- configuration, state, report ------------------------------------------------------

@dataclass(frozen=True)
class PolicyGradientConfig:
    """Options of :func:`train_policy_gradient` (thesis values where it gives them:
    window 50k, ``C_t(x) = 10 x``, batch 64, learning rate 1e-4)."""

    mandatory: tuple[int, int] = (300, 700)
    window: int = 50_000
    steps_per_node: float = 10.0
    batch: int = 64
    lr: float = 1e-4
    seed: int = 0
    hyperparameters: dict[str, Any] = field(default_factory=dict)
    save_every: int = 10
    max_instances: int | None = None
    max_seconds: float | None = None
    device: str = "cpu"

    def __post_init__(self) -> None:
        low, high = self.mandatory
        if not 2 <= low <= high:
            raise ValueError(f"mandatory must be (low, high) with 2 <= low <= high, got "
                             f"{self.mandatory!r}")
        if self.window < 1 or self.batch < 1 or self.save_every < 1:
            raise ValueError("window, batch and save_every must be >= 1")
        if not (self.steps_per_node > 0 and math.isfinite(self.steps_per_node)):
            raise ValueError(f"steps_per_node must be > 0, got {self.steps_per_node!r}")
        if not (self.lr >= 0 and math.isfinite(self.lr)):
            raise ValueError(f"lr must be a finite number >= 0, got {self.lr!r}")
        if self.max_instances is not None and self.max_instances < 0:
            raise ValueError("max_instances must be >= 0")
        if self.max_seconds is not None and not self.max_seconds > 0:
            raise ValueError("max_seconds must be > 0")


@dataclass
class PolicyGradientReport:
    """What a run did.  ``history``: one dict per instance (``instance``,
    ``mandatory``, ``gcn_cost``, ``random_cost``, ``gcn_better``, ``steps``, ``loss``
    (mean over its steps), ``window``, ``seconds`` and its parts ``order_seconds``,
    ``improve_seconds``, ``train_seconds``)."""

    instances: int
    steps: int
    seconds: float
    gcn_better: int
    ties: int
    window: int
    stopped: str  # "instances" or "time_limit"
    resumed_from: int
    history: list[dict[str, float]]
    architecture: str = AGNOSTIC
    hyperparameters: dict[str, Any] = field(default_factory=dict)
    device: str = "cpu"
    checkpoint: Path | None = None
    resume_file: Path | None = None
    window_file: Path | None = None
    curves: Path | None = None
    #: steps left of the last instance (cut by the time limit; a resumed run does them)
    pending_steps: int = 0

    @property
    def gcn_better_share(self) -> float:
        return self.gcn_better / self.instances if self.instances else math.nan


def _share(rows: Sequence[dict[str, float]]) -> float:
    return float(np.mean([r["gcn_better"] for r in rows])) if rows else math.nan


# -- one instance ----------------------------------------------------------------------

def _draw(graph: Graph, low: int, high: int, rng: np.random.Generator
          ) -> tuple[int, int, np.ndarray]:
    from maneuver.problems.itinerary.generators import uniform_instances

    mission = uniform_instances(graph, 1, (low, high), seed=rng)[0]
    return mission.start_index, mission.dest_index, np.asarray(mission.required_indices,
                                                               dtype=np.int64)


def _terminal_costs(dist: np.ndarray, start: int, dest: int,
                    mandatory: np.ndarray) -> np.ndarray:
    terminals = np.concatenate([[start], mandatory, [dest]])
    return np.asarray(dist[np.ix_(terminals, terminals)], dtype=np.float64)


def _cost(costs: np.ndarray, order: Sequence[int]) -> float:
    sequence = [0, *order, costs.shape[0] - 1]
    return float(costs[sequence[:-1], sequence[1:]].sum())


def batch_loss(module: torch.nn.Module, graph: Graph, current: np.ndarray,
               dest: np.ndarray, masks: np.ndarray, labels: np.ndarray,
               device: torch.device) -> torch.Tensor:
    """Mean cross-entropy (Eq. 3.10) of a batch over its remaining nodes, the module
    in its current mode (train for a gradient step)."""
    inputs = graph_inputs(graph, device)
    features = torch.from_numpy(inputs.features(current, dest, masks)).to(device)
    rows, nodes = np.nonzero(masks)
    rows_t, nodes_t = torch.from_numpy(rows).to(device), torch.from_numpy(nodes).to(device)
    scores = node_scores(module, inputs, features, rows_t, nodes_t, dense_hidden=True)
    logits = torch.full(masks.shape, float("-inf"), dtype=scores.dtype, device=device)
    logits = logits.index_put((rows_t, nodes_t), scores)
    log_p = torch.log_softmax(logits, dim=1)
    target = torch.from_numpy(labels).to(device)
    return -log_p.gather(1, target[:, None]).squeeze(1).mean()


# -- the loop --------------------------------------------------------------------------

def train_policy_gradient(graph: Graph, config: PolicyGradientConfig, *,
                          checkpoint_path: str | os.PathLike[str] | None = None,
                          resume: bool = False, improve: Improve | None = None,
                          graph_name: str = "graph", progress: bool = True,
                          stream: TextIO | None = None, curves: bool = True,
                          on_instance: Callable[[dict[str, float]], None] | None = None,
                          ) -> PolicyGradientReport:
    """Algorithm 3 on ``graph`` (see the module docstring) until ``config.max_instances``
    instances (resumed ones included) or ``config.max_seconds`` seconds of training
    (resumed runs included; checked between gradient steps too, the steps left of a
    cut instance are done first by the resumed run).  ``improve``: the local search
    (default 2-opt).  ``on_instance(row)`` is called after each instance's steps."""
    if resume and checkpoint_path is None:
        raise ValueError("resume needs checkpoint_path (the resume file lies beside it)")
    if graph.n > encoding.ALL_PAIRS_MAX_NODES:
        raise ValueError(f"policy gradient reads the all-pairs distances: at most "
                         f"{encoding.ALL_PAIRS_MAX_NODES} nodes, got {graph.n}")
    stream = stream if stream is not None else sys.stderr
    improve = improve if improve is not None else _default_improve()
    device = resolve_device(config.device)
    low, high = config.mandatory
    high = min(high, graph.n - 2)
    low = min(low, high)
    if high < 2:
        raise ValueError(f"the graph has {graph.n} nodes: too few for 2 mandatory nodes")
    hyper = default_hyperparameters(AGNOSTIC, head="node", **config.hyperparameters)
    run_config = {"graph": graph.fingerprint(), "architecture": AGNOSTIC,
                  "hyperparameters": dict(hyper), "lr": float(config.lr),
                  "batch": int(config.batch), "window": int(config.window),
                  "steps_per_node": float(config.steps_per_node),
                  "mandatory": [int(low), int(high)], "seed": int(config.seed)}
    torch.manual_seed(config.seed)
    module = build_itinerary_gcn(**hyper).to(device)
    optimizer = torch.optim.Adam(module.parameters(), lr=config.lr)
    rng = np.random.default_rng(config.seed)
    window = PairWindow(config.window, graph.n)
    checkpoint = None if checkpoint_path is None else Path(checkpoint_path)
    files = (None, None) if checkpoint is None else (resume_path(checkpoint),
                                                     window_path(checkpoint))
    resume_file, window_file = files
    history: list[dict[str, float]] = []
    state = {"instances": 0, "steps": 0, "gcn_better": 0, "ties": 0, "seconds": 0.0,
             "pending_steps": 0}
    row: dict[str, float] | None = None  # the instance whose steps are running
    if resume:
        payload = load_resume(resume_file, format_name=RESUME_FORMAT, version=RESUME_VERSION,
                              config=run_config, what="policy-gradient resume file")
        module.load_state_dict(payload["model"])
        optimizer.load_state_dict(payload["optimizer"])
        torch.set_rng_state(payload["torch_rng"])
        if device.type == "cuda" and payload.get("cuda_rng") is not None:
            torch.cuda.set_rng_state_all(payload["cuda_rng"])
        rng.bit_generator.state = json.loads(payload["numpy_rng"])
        state.update({key: payload["state"][key] for key in state})
        history = [dict(r) for r in payload["history"]]
        row = dict(payload["row"]) if payload.get("row") else None
        window = PairWindow.load(window_file, capacity=config.window, n=graph.n)
        if window.added != int(payload["window_added"]):
            raise InputError(f"the window file counts {window.added} added pairs, the "
                             f"resume file {payload['window_added']}: they were not "
                             "written together", source=str(window_file), field="added")
    resumed_from = int(state["instances"])
    order_guide = FastGuidedOrder(module, device)
    dist = graph_inputs(graph, device).dist
    assert dist is not None  # graph.n <= encoding.ALL_PAIRS_MAX_NODES

    def budget_left() -> bool:
        return config.max_seconds is None or state["seconds"] < config.max_seconds

    def write_files() -> None:
        if checkpoint is None:
            return
        share = state["gcn_better"] / state["instances"] if state["instances"] else None
        summary = training_summary(
            instances=int(state["instances"]), seconds=round(state["seconds"], 3),
            seed=config.seed, steps=int(state["steps"]), method="policy_gradient",
            target="next_mandatory", graph=graph_name, trained_on=graph.fingerprint(),
            nodes=graph.n, mandatory=[int(low), int(high)], window=int(config.window),
            steps_per_node=float(config.steps_per_node), batch=int(config.batch),
            lr=float(config.lr), device=str(device), gcn_better=int(state["gcn_better"]),
            gcn_better_share=share,
            gcn_better_share_last_100=None if not history else _share(history[-100:]))
        weights = dict(module.state_dict())
        if drawing["rng"] and drawing["buffers"] is not None:  # cut inside a step
            weights.update(drawing["buffers"])  # the batch-norm statistics before it
        save_itinerary_checkpoint(checkpoint, weights, hyper, AGNOSTIC, None, summary)
        window.save(window_file)
        save_resume({
            "format": RESUME_FORMAT, "version": RESUME_VERSION, "config": run_config,
            "model": weights, "optimizer": optimizer.state_dict(),
            "torch_rng": (drawing["torch"] if drawing["rng"] and drawing["torch"] is not None
                          else torch.get_rng_state()),
            "cuda_rng": torch.cuda.get_rng_state_all() if device.type == "cuda" else None,
            "numpy_rng": drawing["rng"] or json.dumps(rng.bit_generator.state),
            "state": dict(state),
            "history": history, "row": row, "window_added": int(window.added)},
            resume_file)
        if curves and history:
            written["curves"] = write_policy_curves(history, curves_path(checkpoint))

    def train_steps(current_row: dict[str, float]) -> bool:
        """The pending steps of ``current_row``; False when the time budget cut them."""
        module.train()
        while state["pending_steps"] > 0:
            if not budget_left():
                return False
            started = time.perf_counter()
            drawing["rng"] = json.dumps(rng.bit_generator.state)  # cut: redo this step
            drawing["torch"] = torch.get_rng_state()  # (its dropout masks too)
            drawing["buffers"] = {key: value.detach().clone()  # batch-norm statistics
                                  for key, value in module.named_buffers()}
            slots = window.sample(rng, config.batch)
            loss = batch_loss(module, graph, *window.pairs(slots), device)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            drawing["rng"] = drawing["torch"] = drawing["buffers"] = None
            spent = time.perf_counter() - started
            state["seconds"] += spent
            state["steps"] += 1
            state["pending_steps"] -= 1
            current_row["steps"] += 1
            current_row["loss_sum"] += float(loss.detach())
            current_row["train_seconds"] += spent
        return True

    def finished(current_row: dict[str, float]) -> dict[str, float]:
        done = {key: value for key, value in current_row.items() if key != "loss_sum"}
        done["loss"] = current_row["loss_sum"] / max(1, current_row["steps"])
        done["seconds"] = (done["order_seconds"] + done["improve_seconds"]
                           + done["train_seconds"])
        done["elapsed"] = state["seconds"]
        return done

    def report_row(done: dict[str, float]) -> None:
        if progress:
            stream.write(_instance_line(done, history) + "\n")
            stream.flush()
        if on_instance is not None:
            on_instance(done)

    stopped = "instances"
    since_save = 0
    written: dict[str, Path | None] = {"curves": None}
    # while an instance is drawn, ordered and improved (or a step's batch drawn and
    # trained on), an interruption saves the RNG states (and batch-norm statistics)
    # from before that draw: the resumed run draws the same instance (batch) again
    drawing: dict[str, Any] = {"rng": None, "torch": None, "buffers": None}
    try:
        while True:
            if row is not None:  # an instance whose steps were cut (resumed run)
                if not train_steps(row):
                    stopped = "time_limit"
                    break
                done = finished(row)
                history.append(done)
                row = None  # from here an interruption saves the instance as done
                report_row(done)
                since_save += 1
                if since_save >= config.save_every:
                    write_files()
                    since_save = 0
            if config.max_instances is not None and state["instances"] >= config.max_instances:
                stopped = "instances"
                break
            if not budget_left():
                stopped = "time_limit"
                break
            started = time.perf_counter()
            drawing["rng"] = json.dumps(rng.bit_generator.state)
            start, dest, mandatory = _draw(graph, low, high, rng)
            k = int(mandatory.size)
            gcn_nodes = order_guide.order(graph, start, dest, mandatory)
            ordered = time.perf_counter()
            terminal_of = {int(node): t for t, node in enumerate(mandatory.tolist(), 1)}
            costs = _terminal_costs(dist, start, dest, mandatory)
            gcn = tuple(improve(costs, [terminal_of[int(v)] for v in gcn_nodes]))
            rand = tuple(improve(costs, (rng.permutation(k) + 1).tolist()))
            gcn_cost, rand_cost = _cost(costs, gcn), _cost(costs, rand)
            better = gcn_cost < rand_cost
            chosen = gcn if better else rand
            improved = time.perf_counter()
            pairs = decompose(start, dest, mandatory[np.asarray(chosen, np.int64) - 1],
                              graph.n)
            drawing["rng"] = None
            window.add(*pairs)
            state["instances"] += 1
            state["gcn_better"] += int(better)
            state["ties"] += int(gcn_cost == rand_cost)
            state["pending_steps"] = steps_for(k, config.steps_per_node)
            state["seconds"] += improved - started
            row = {"instance": int(state["instances"]), "mandatory": k,
                   "gcn_cost": gcn_cost, "random_cost": rand_cost, "gcn_better": int(better),
                   "steps": 0, "loss_sum": 0.0, "window": len(window),
                   "order_seconds": ordered - started, "improve_seconds": improved - ordered,
                   "train_seconds": 0.0}
    except KeyboardInterrupt:
        write_files()
        where = (f"checkpoint {checkpoint}, resume file {resume_file} (after "
                 f"{state['instances']} instances); rerun with --resume to continue"
                 if checkpoint is not None else "nothing saved (no checkpoint path)")
        stream.write(f"policy gradient interrupted: {where}\n")
        stream.flush()
        raise
    write_files()
    return PolicyGradientReport(
        instances=int(state["instances"]), steps=int(state["steps"]),
        seconds=float(state["seconds"]), gcn_better=int(state["gcn_better"]),
        ties=int(state["ties"]), window=len(window), stopped=stopped,
        resumed_from=resumed_from, history=history, hyperparameters=hyper,
        device=str(device), checkpoint=checkpoint, resume_file=resume_file,
        window_file=window_file, curves=written["curves"],
        pending_steps=int(state["pending_steps"]))


def _instance_line(row: dict[str, float], history: Sequence[dict[str, float]]) -> str:
    return (f"instance {int(row['instance'])}: |M| {int(row['mandatory'])}, 2-opt from GCN "
            f"{row['gcn_cost']:.0f} vs from random {row['random_cost']:.0f} "
            f"({'GCN' if row['gcn_better'] else 'random'} kept); GCN better on "
            f"{_share(history):.0%} of {len(history)} (last 20: "
            f"{_share(history[-20:]):.0%}); {int(row['steps'])} steps, loss "
            f"{row['loss']:.3f}; window {int(row['window'])}; {row['seconds']:.1f} s "
            f"(order {row['order_seconds']:.1f}, 2-opt {row['improve_seconds']:.1f}, "
            f"training {row['train_seconds']:.1f})")


def write_policy_curves(history: Sequence[dict[str, float]], path: Path,
                        rolling: int = 20) -> Path | None:
    """Three panels per instance: the mean loss of its steps, the share of the last
    ``rolling`` instances where GCN + 2-opt beat random + 2-opt, and the ratio of the
    two converged costs; ``None`` without matplotlib."""
    from maneuver.plotting import pyplot_or_none

    plt = pyplot_or_none()
    if plt is None:
        return None
    x = [r["instance"] for r in history]
    wins = np.array([r["gcn_better"] for r in history], dtype=float)
    kernel = np.ones(min(rolling, len(wins)))
    share = np.convolve(wins, kernel, mode="full")[:len(wins)] / np.minimum(
        np.arange(1, len(wins) + 1), kernel.size)
    figure, axes = plt.subplots(1, 3, figsize=(15, 3.6))
    axes[0].plot(x, [r["loss"] for r in history])
    axes[0].set_title("cross-entropy (mean of the instance's steps)")
    axes[1].plot(x, share)
    axes[1].set_ylim(0, 1)
    axes[1].set_title(f"GCN + 2-opt better than random + 2-opt (last {rolling})")
    axes[2].plot(x, [r["gcn_cost"] / r["random_cost"] if r["random_cost"] else 1.0
                     for r in history])
    axes[2].axhline(1.0, color="grey", linewidth=0.8)
    axes[2].set_title("converged cost: GCN start / random start")
    for axis in axes:
        axis.set_xlabel("instance")
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path
