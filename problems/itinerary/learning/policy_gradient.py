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
``model.curves.png`` (:mod:`.policy_curves`).  The instances are the epochs of the
shared trainer (:mod:`maneuver.plugins.learning.trainer`, keeping the latest state):
the files are written every ``save_every`` instances, at the end, and on an
interruption (``KeyboardInterrupt`` keeps what was done, then is raised again);
``resume=True`` continues exactly where the files stop.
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
from maneuver.plugins.learning import trainer
from maneuver.plugins.learning.checkpoints import training_summary
from maneuver.plugins.learning.devices import resolve_device
from maneuver.plugins.learning.resume import resume_path
from maneuver.plugins.learning.torch_state import restore_training_state, training_state
from maneuver.problems.itinerary.learning import encoding
from maneuver.problems.itinerary.learning.fast_order import (
    FastGuidedOrder,
    graph_inputs,
    node_scores,
)
from maneuver.problems.itinerary.learning.networks import (
    AGNOSTIC,
    build_itinerary_gcn,
    default_hyperparameters,
    save_itinerary_checkpoint,
)
from maneuver.problems.itinerary.learning.pair_window import (
    PairWindow,
    decompose,
    window_path,
)
from maneuver.problems.itinerary.learning.policy_curves import (
    gcn_better_share,
    instance_line,
    write_policy_curves,
)
from maneuver.problems.itinerary.model import Graph

__all__ = ["RESUME_FORMAT", "Improve", "PairWindow", "PolicyGradientConfig",
           "PolicyGradientReport", "decompose", "steps_for", "train_policy_gradient",
           "window_path"]

RESUME_FORMAT = "maneuver-itinerary-policy-gradient-resume"
RESUME_VERSION = 1

#: ``improve(costs, order) -> order``: a local search on the terminal matrix
#: (terminal 0 the start, ``k + 1`` the destination, ``order`` a permutation of 1..k).
Improve = Callable[[np.ndarray, Sequence[int]], Sequence[int]]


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
    device = resolve_device(config.device)
    low, high = config.mandatory
    high = min(high, graph.n - 2)
    low = min(low, high)
    if high < 2:
        raise ValueError(f"the graph has {graph.n} nodes: too few for 2 mandatory nodes")
    checkpoint = None if checkpoint_path is None else Path(checkpoint_path)
    instances = _Instances(graph, config, (low, high), device,
                           improve if improve is not None else _default_improve(),
                           checkpoint, graph_name)
    run = trainer.run_training(instances.task(), trainer.DriverOptions(
        max_epochs=config.max_instances, max_seconds=config.max_seconds, seed=config.seed,
        checkpoint=checkpoint, resume=resume,
        resume_format=trainer.ResumeFormat(RESUME_FORMAT, RESUME_VERSION, instances.config,
                                           what="policy-gradient resume file"),
        keep="latest", save_every=config.save_every, curves=curves, progress=progress,
        stream=stream if stream is not None else sys.stderr, on_epoch=on_instance,
        limit_reason="instances", done_reason=None, loop_keys=("history",)))
    counters = instances.counters
    return PolicyGradientReport(
        instances=int(counters["instances"]), steps=int(counters["steps"]),
        seconds=float(run.seconds), gcn_better=int(counters["gcn_better"]),
        ties=int(counters["ties"]), window=len(instances.window), stopped=run.stopped,
        resumed_from=instances.resumed_from, history=run.history,
        hyperparameters=instances.hyper, device=str(instances.device),
        checkpoint=checkpoint,
        resume_file=None if checkpoint is None else resume_path(checkpoint),
        window_file=None if checkpoint is None else window_path(checkpoint),
        curves=run.curves, pending_steps=int(counters["pending_steps"]))


class _Instances:
    """Algorithm 3's instances as the epochs of the shared trainer
    (:mod:`maneuver.plugins.learning.trainer`, ``keep="latest"``): epoch ``e`` draws
    instance ``e``, improves both orders, adds the pairs to the window and runs its
    ``C_t(|M|)`` steps.

    Why the ``drawing`` snapshots: while an instance is drawn, ordered and improved
    (or a step's batch drawn and trained on), an interruption saves the RNG states
    (and batch-norm statistics) from before that draw, so the resumed run draws the
    same instance (batch) again; a time limit inside the steps keeps the instance as
    ``row`` with its ``pending_steps``, done first by the resumed run.
    """

    def __init__(self, graph: Graph, config: PolicyGradientConfig, mandatory: tuple[int, int],
                 device: torch.device, improve: Improve, checkpoint: Path | None,
                 graph_name: str) -> None:
        self.graph, self.settings, self.mandatory = graph, config, mandatory
        self.device, self.improve, self.checkpoint = device, improve, checkpoint
        self.graph_name = graph_name
        self.hyper = default_hyperparameters(AGNOSTIC, head="node", **config.hyperparameters)
        self.config = {"graph": graph.fingerprint(), "architecture": AGNOSTIC,
                       "hyperparameters": dict(self.hyper), "lr": float(config.lr),
                       "batch": int(config.batch), "window": int(config.window),
                       "steps_per_node": float(config.steps_per_node),
                       "mandatory": [int(mandatory[0]), int(mandatory[1])],
                       "seed": int(config.seed)}
        torch.manual_seed(config.seed)
        self.module = build_itinerary_gcn(**self.hyper).to(device)
        self.optimizer = torch.optim.Adam(self.module.parameters(), lr=config.lr)
        self.rng = np.random.default_rng(config.seed)
        self.window = PairWindow(config.window, graph.n)
        self.counters: dict[str, Any] = {"instances": 0, "steps": 0, "gcn_better": 0,
                                         "ties": 0, "seconds": 0.0, "pending_steps": 0}
        self.row: dict[str, float] | None = None  # the instance whose steps are running
        self.drawing: dict[str, Any] = {"rng": None, "torch": None, "buffers": None}
        self.resumed_from = 0
        self.order_guide = FastGuidedOrder(self.module, device)
        self.dist = graph_inputs(graph, device).dist
        assert self.dist is not None  # graph.n <= encoding.ALL_PAIRS_MAX_NODES

    def task(self) -> trainer.TrainingTask:
        return trainer.TrainingTask(
            train_epoch=self.train_epoch, state=self.state, load_state=self.load_state,
            epoch_line=lambda row, improved, note, run: instance_line(row, run.history),
            save_checkpoint=self.save_checkpoint, write_curves=write_policy_curves,
            interrupted_line=self.interrupted_line)

    def train_epoch(self, epoch: int, order: np.ndarray | None,
                    clock: trainer.TrainingClock) -> trainer.Row | None:
        """Instance ``epoch`` (drawn unless a resumed run's was cut in its steps),
        then its steps; ``None`` when the time budget cut them."""
        if self.row is None:
            self._draw()
        row = self.row
        assert row is not None
        if not self._train_steps(row, clock):
            return None
        done = {key: value for key, value in row.items() if key != "loss_sum"}
        done["loss"] = row["loss_sum"] / max(1, row["steps"])
        done["seconds"] = (done["order_seconds"] + done["improve_seconds"]
                           + done["train_seconds"])
        done["elapsed"] = clock.spent()
        self.row = None  # from here an interruption saves the instance as done
        return done

    def _draw(self) -> None:
        """Lines 3-11 of Algorithm 3: an instance, both orders improved, the better
        one's pairs into the window; its steps become pending."""
        graph, rng, counters = self.graph, self.rng, self.counters
        started = time.perf_counter()
        self.drawing["rng"] = json.dumps(rng.bit_generator.state)
        start, dest, mandatory = _draw(graph, *self.mandatory, rng)
        k = int(mandatory.size)
        gcn_nodes = self.order_guide.order(graph, start, dest, mandatory)
        ordered = time.perf_counter()
        terminal_of = {int(node): t for t, node in enumerate(mandatory.tolist(), 1)}
        costs = _terminal_costs(self.dist, start, dest, mandatory)
        gcn = tuple(self.improve(costs, [terminal_of[int(v)] for v in gcn_nodes]))
        rand = tuple(self.improve(costs, (rng.permutation(k) + 1).tolist()))
        gcn_cost, rand_cost = _cost(costs, gcn), _cost(costs, rand)
        better = gcn_cost < rand_cost
        chosen = gcn if better else rand
        improved = time.perf_counter()
        pairs = decompose(start, dest, mandatory[np.asarray(chosen, np.int64) - 1], graph.n)
        self.drawing["rng"] = None
        self.window.add(*pairs)
        counters["instances"] += 1
        counters["gcn_better"] += int(better)
        counters["ties"] += int(gcn_cost == rand_cost)
        counters["pending_steps"] = steps_for(k, self.settings.steps_per_node)
        self.row = {"instance": int(counters["instances"]), "mandatory": k,
                    "gcn_cost": gcn_cost, "random_cost": rand_cost,
                    "gcn_better": int(better), "steps": 0, "loss_sum": 0.0,
                    "window": len(self.window), "order_seconds": ordered - started,
                    "improve_seconds": improved - ordered, "train_seconds": 0.0}

    def _train_steps(self, row: dict[str, float], clock: trainer.TrainingClock) -> bool:
        """The pending steps of ``row`` (line 12); False when the time budget cut them."""
        module, drawing, counters = self.module, self.drawing, self.counters
        module.train()
        while counters["pending_steps"] > 0:
            if clock.exhausted():
                return False
            started = time.perf_counter()
            drawing["rng"] = json.dumps(self.rng.bit_generator.state)  # cut: redo this step
            drawing["torch"] = torch.get_rng_state()  # (its dropout masks too)
            drawing["buffers"] = {key: value.detach().clone()  # batch-norm statistics
                                  for key, value in module.named_buffers()}
            slots = self.window.sample(self.rng, self.settings.batch)
            loss = batch_loss(module, self.graph, *self.window.pairs(slots), self.device)
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self.optimizer.step()
            drawing["rng"] = drawing["torch"] = drawing["buffers"] = None
            counters["steps"] += 1
            counters["pending_steps"] -= 1
            row["steps"] += 1
            row["loss_sum"] += float(loss.detach())
            row["train_seconds"] += time.perf_counter() - started
        return True

    def _weights(self) -> dict[str, torch.Tensor]:
        """The network's weights, those of before a step cut in the middle."""
        weights = dict(self.module.state_dict())
        if self.drawing["rng"] and self.drawing["buffers"] is not None:  # cut inside a step
            weights.update(self.drawing["buffers"])  # the batch-norm statistics before it
        return weights

    def save_checkpoint(self, run: trainer.TrainingRun) -> None:
        """The checkpoint of the run as it stands, and the window beside it."""
        if self.checkpoint is None:
            return
        counters, config, history = self.counters, self.settings, run.history
        instances = int(counters["instances"])
        summary = training_summary(
            instances=instances, seconds=round(run.seconds, 3), seed=config.seed,
            steps=int(counters["steps"]), method="policy_gradient", target="next_mandatory",
            graph=self.graph_name, trained_on=self.graph.fingerprint(), nodes=self.graph.n,
            mandatory=list(self.config["mandatory"]), window=int(config.window),
            steps_per_node=float(config.steps_per_node), batch=int(config.batch),
            lr=float(config.lr), device=str(self.device),
            gcn_better=int(counters["gcn_better"]),
            gcn_better_share=counters["gcn_better"] / instances if instances else None,
            gcn_better_share_last_100=None if not history else gcn_better_share(history[-100:]))
        save_itinerary_checkpoint(self.checkpoint, self._weights(), self.hyper, AGNOSTIC,
                                  None, summary)
        self.window.save(window_path(self.checkpoint))

    def state(self, run: trainer.TrainingRun) -> dict[str, Any]:
        drawing = self.drawing
        self.counters["seconds"] = run.seconds
        # cut inside a step: the torch generator of before it (its dropout masks)
        return {**training_state(self.module, self.optimizer, self.device,
                                 weights=self._weights(),
                                 torch_rng=drawing["torch"] if drawing["rng"] else None),
                "numpy_rng": drawing["rng"] or json.dumps(self.rng.bit_generator.state),
                "state": dict(self.counters), "row": self.row,
                "window_added": int(self.window.added)}

    def load_state(self, payload: dict[str, Any], run: trainer.TrainingRun) -> None:
        restore_training_state(payload, self.module, self.optimizer, self.device)
        self.rng.bit_generator.state = json.loads(payload["numpy_rng"])
        self.counters.update({key: payload["state"][key] for key in self.counters})
        run.seconds = float(self.counters["seconds"])
        self.row = dict(payload["row"]) if payload.get("row") else None
        assert self.checkpoint is not None  # resume needs it
        window_file = window_path(self.checkpoint)
        self.window = PairWindow.load(window_file, capacity=self.settings.window,
                                      n=self.graph.n)
        if self.window.added != int(payload["window_added"]):
            raise InputError(f"the window file counts {self.window.added} added pairs, the "
                             f"resume file {payload['window_added']}: they were not "
                             "written together", source=str(window_file), field="added")
        self.resumed_from = int(self.counters["instances"])

    def interrupted_line(self, run: trainer.TrainingRun, epoch: int) -> str:
        checkpoint = self.checkpoint
        where = (f"checkpoint {checkpoint}, resume file {resume_path(checkpoint)} (after "
                 f"{self.counters['instances']} instances); rerun with --resume to continue"
                 if checkpoint is not None else "nothing saved (no checkpoint path)")
        return f"policy gradient interrupted: {where}"
