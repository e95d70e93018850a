"""Value iteration for a learned value of instances (thesis §4.2.1), model-agnostic.

The planning domain is the one of §3.3.3 (Table 3.4 / 4.1): a state is an instance
``s = (current, dest, M)``; its successors move along one out-arc ``(current, v)``
of the graph, cost the arc's weight, and drop ``v`` from ``M``; the termination
states ``(v, v, ∅)`` have value 0 and no successors.  Eq. 4.2 gives the target of a
generated state from the model's own estimates of its successors:

    V(s) = min over s' in succ(s) of ( c(s, s') + gamma * f(s') ),  f(termination) = 0.

The pair ``(s, V(s))`` joins the replay window ``W`` (fixed size, the oldest pair
dropped first, as the replay memory of Mnih et al. 2013) and, after every generated
instance (``train_every=1``), the model takes one training step on a random batch of
``W`` (mean squared loss, Eq. 4.1, on the model side).

The instance generator grows the difficulty with the number ``t`` of instances
generated (:class:`DifficultySchedule`): easy instances first (few mandatory nodes,
all near the destination, so close to a termination state in the planning domain),
then ever more mandatory nodes spread ever farther, so that values learnt near the
termination states can propagate to their predecessors through Eq. 4.2.

Nothing here imports torch: the model is anything with ``predict(states) -> values``
and ``train_step(states, targets) -> loss`` (:class:`ValueModel`), states being a
:class:`StateBatch` of arrays that the model side encodes (Eq. 3.8 features).  The
thesis reports that the learned value is inaccurate beyond 5 mandatory nodes;
:func:`value_errors_by_size` measures the relative error against exact optima per
``|M|`` so that the claim can be checked rather than assumed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol

import numpy as np

from maneuver.budget import Budget
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.problems.itinerary.paths.shortest_paths import shortest_paths
from maneuver.problems.itinerary.solvers.held_karp import held_karp

__all__ = ["DifficultySchedule", "ReplayWindow", "SizeError", "StateBatch", "ValueHistory",
           "ValueModel", "bellman_targets", "exact_value", "run_value_iteration",
           "value_errors_by_size"]


class StateBatch(NamedTuple):
    """``B`` planning states: ``current``, ``dest`` (int32, ``B``), ``mandatory`` (bool,
    ``B x n``, the nodes still to visit; never ``current``)."""

    current: np.ndarray
    dest: np.ndarray
    mandatory: np.ndarray


class ValueModel(Protocol):
    """What value iteration needs of a model (a torch GCN with a value head, a table)."""

    def predict(self, states: StateBatch) -> np.ndarray:
        """Estimated optimal cost ``f(s)`` of each state (float array, ``B``)."""
        ...

    def train_step(self, states: StateBatch, targets: np.ndarray) -> float:
        """One gradient step towards ``targets``; returns the batch loss."""
        ...


class ReplayWindow:
    """The window ``W``: at most ``capacity`` pairs ``(state, target)``, oldest out first."""

    def __init__(self, capacity: int, n: int) -> None:
        if capacity < 1:
            raise ValueError(f"window capacity must be >= 1, got {capacity!r}")
        self.capacity = int(capacity)
        self.current = np.zeros(capacity, np.int32)
        self.dest = np.zeros(capacity, np.int32)
        self.mandatory = np.zeros((capacity, n), bool)
        self.target = np.zeros(capacity, np.float64)
        self.added = 0  # pairs ever added; slot of the next one is added % capacity

    def __len__(self) -> int:
        return min(self.added, self.capacity)

    def add(self, current: int, dest: int, mandatory: np.ndarray, target: float) -> None:
        """Store one pair, overwriting the oldest once full."""
        slot = self.added % self.capacity
        self.current[slot] = current
        self.dest[slot] = dest
        self.mandatory[slot] = mandatory
        self.target[slot] = target
        self.added += 1

    def sample(self, size: int, rng: np.random.Generator) -> tuple[StateBatch, np.ndarray]:
        """``size`` pairs drawn uniformly (with replacement when ``W`` holds fewer)."""
        held = len(self)
        picks = rng.choice(held, size=size, replace=held < size)
        return (StateBatch(self.current[picks], self.dest[picks], self.mandatory[picks]),
                self.target[picks])


@dataclass(frozen=True)
class DifficultySchedule:
    """The growing-difficulty instance generator of §4.2.1.

    After ``t`` instances the level is ``L = min(t // level_every, max_mandatory)``;
    an instance draws ``|M|`` uniformly in ``[max(0, L - spread), L]`` ("a random
    number of mandatory nodes between a lower value and an upper value, ... increasing
    these bounds every few instances"), so the probability of ``k`` mandatory nodes
    is 0 until level ``k`` and grows as the level reaches it.  Its start and mandatory
    nodes come from the ``ceil(n (L + 1) / (max_mandatory + 1))`` nodes nearest to the
    destination (cost to reach it; at least ``|M| + 2`` nodes), so the probability of
    a start far from the destination grows with ``t`` as well, up to the whole graph
    at the last level.  A draw that is a termination state (start = dest, no
    mandatory node) is redrawn with another start.
    """

    max_mandatory: int = 6
    level_every: int = 200
    spread: int = 2

    def __post_init__(self) -> None:
        for name in ("max_mandatory", "level_every"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)!r}")
        if self.spread < 0:
            raise ValueError(f"spread must be >= 0, got {self.spread!r}")

    def level(self, t: int) -> int:
        """The level after ``t`` generated instances."""
        return min(t // self.level_every, self.max_mandatory)

    def draw(self, t: int, to_dest: np.ndarray, dest: int,
             rng: np.random.Generator) -> tuple[int, np.ndarray]:
        """``(start, mandatory node indices)`` of instance ``t`` towards ``dest``;
        ``to_dest[v]`` is the cost from ``v`` to ``dest`` (``inf``: cannot reach)."""
        n = to_dest.size
        level = self.level(t)
        k = int(rng.integers(max(0, level - self.spread), level, endpoint=True))
        reachable = np.flatnonzero(np.isfinite(to_dest))
        k = min(k, max(reachable.size - 2, 0))
        nearest = reachable[np.argsort(to_dest[reachable], kind="stable")]
        pool_size = math.ceil(n * (level + 1) / (self.max_mandatory + 1))
        pool = nearest[:min(nearest.size, max(pool_size, k + 2))]
        while True:
            start = int(pool[rng.integers(pool.size)])
            if k or start != dest:
                break
        others = pool[(pool != start) & (pool != dest)]
        mandatory = np.sort(rng.choice(others, size=k, replace=False)) if k else others[:0]
        return start, mandatory.astype(np.int64)


def _out_arcs(graph: Graph) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(graph.out_indices[graph.out_indptr[u]:graph.out_indptr[u + 1]].astype(np.int64),
             graph.out_weights[graph.out_indptr[u]:graph.out_indptr[u + 1]])
            for u in range(graph.n)]


def bellman_targets(graph: Graph, model: ValueModel, states: StateBatch, gamma: float,
                    arcs: list[tuple[np.ndarray, np.ndarray]] | None = None) -> np.ndarray:
    """Eq. 4.2 for each state: ``min`` over its successors of ``c + gamma * f(s')``.

    The successors of all states are priced by one ``model.predict`` call; a
    termination successor counts 0.  A state without successors gets ``inf``.
    """
    arcs = _out_arcs(graph) if arcs is None else arcs
    owners, heads, costs = [], [], []
    for row, u in enumerate(states.current.tolist()):
        to, weight = arcs[u]
        owners.append(np.full(to.size, row, np.int64))
        heads.append(to)
        costs.append(weight)
    owner = np.concatenate(owners) if owners else np.empty(0, np.int64)
    head = np.concatenate(heads) if heads else np.empty(0, np.int64)
    cost = np.concatenate(costs) if costs else np.empty(0, np.float64)
    remaining = states.mandatory[owner].copy()
    remaining[np.arange(owner.size), head] = False
    dest = states.dest[owner]
    terminal = (head == dest) & ~remaining.any(axis=1)
    future = np.zeros(owner.size, np.float64)
    if (~terminal).any():
        keep = ~terminal
        successor = StateBatch(head[keep].astype(np.int32), dest[keep].astype(np.int32),
                               remaining[keep])
        future[keep] = np.asarray(model.predict(successor), dtype=np.float64).reshape(-1)
    totals = cost + gamma * future
    targets = np.full(states.current.shape[0], math.inf)
    np.minimum.at(targets, owner, totals)
    return targets


@dataclass
class ValueHistory:
    """One row per generated instance: its ``|M|``, target, the loss of the training
    step that followed (``nan`` when none), and the window size."""

    k: list[int] = field(default_factory=list)
    target: list[float] = field(default_factory=list)
    loss: list[float] = field(default_factory=list)
    window: list[int] = field(default_factory=list)
    seconds: float = 0.0
    stopped: str = "steps"

    def __len__(self) -> int:
        return len(self.k)


def _expired(deadline: Any) -> bool:
    if deadline is None:
        return False
    if hasattr(deadline, "expired"):
        return bool(deadline.expired())
    return time.monotonic() >= float(deadline)


def run_value_iteration(graph: Graph, model: ValueModel, *, steps: int, window: int,
                        batch: int, gamma: float = 0.9, seed: int,
                        deadline: Any = None, progress: bool = True,
                        schedule: DifficultySchedule | None = None,
                        train_every: int = 1) -> ValueHistory:
    """Value iteration (§4.2.1): ``steps`` generated instances, Eq. 4.2 targets from
    the current model, the window ``W`` of ``window`` pairs, a training step on
    ``batch`` random pairs of ``W`` every ``train_every`` instances.

    ``deadline``: a :class:`~maneuver.budget.Deadline` (or anything with
    ``expired()``), or a ``time.monotonic()`` instant; the run stops there with
    ``history.stopped = "deadline"``.  Destinations are drawn uniformly.
    """
    from maneuver.progress import Progress

    if steps < 0 or batch < 1 or train_every < 1:
        raise ValueError("steps must be >= 0, batch and train_every >= 1")
    if not 0 < gamma <= 1:
        raise ValueError(f"gamma must be in (0, 1], got {gamma!r}")
    schedule = schedule or DifficultySchedule()
    rng = np.random.default_rng(seed)
    dist = shortest_paths(graph).dist
    arcs = _out_arcs(graph)
    memory = ReplayWindow(window, graph.n)
    history = ValueHistory()
    bar = Progress(steps, "value iteration", enabled=progress)
    last_loss = math.nan
    started = time.perf_counter()
    try:
        for t in range(steps):
            if _expired(deadline):
                history.stopped = "deadline"
                break
            dest = int(rng.integers(graph.n))
            start, mandatory = schedule.draw(t, dist[:, dest], dest, rng)
            mask = np.zeros((1, graph.n), bool)
            mask[0, mandatory] = True
            state = StateBatch(np.array([start], np.int32), np.array([dest], np.int32), mask)
            target = float(bellman_targets(graph, model, state, gamma, arcs)[0])
            if not math.isfinite(target):
                continue  # a dead end of a directed graph: no successor to learn from
            memory.add(start, dest, mask[0], target)
            loss = math.nan
            if (t + 1) % train_every == 0:
                states, targets = memory.sample(batch, rng)
                loss = float(model.train_step(states, targets))
            history.k.append(int(mandatory.size))
            history.target.append(target)
            history.loss.append(loss)
            history.window.append(len(memory))
            last_loss = loss if math.isfinite(loss) else last_loss
            bar.advance(note=f"|M| {mandatory.size}, loss {last_loss:.4g}")
    finally:
        bar.close()
    history.seconds = time.perf_counter() - started
    return history


def exact_value(dist: np.ndarray, current: int, dest: int,
                mandatory: Iterable[int]) -> float:
    """The optimal cost of ``(current, dest, M)`` (Held-Karp on the terminal matrix)."""
    terminals = [int(current), *(int(m) for m in mandatory), int(dest)]
    costs = dist[np.ix_(terminals, terminals)]
    if not np.isfinite(costs).all():
        return math.inf
    solution = held_karp(costs, Budget().start())
    if not solution.proven_optimal:
        raise ValueError(f"Held-Karp could not solve |M| = {len(terminals) - 2} exactly")
    return float(solution.cost)


@dataclass(frozen=True)
class SizeError:
    """Relative error ``|f(s) - V*(s)| / V*(s)`` of a model over missions of one ``|M|``."""

    count: int
    mean: float
    median: float
    worst: float


def value_errors_by_size(graph: Graph, model: ValueModel,
                         missions: Sequence[Mission], *,
                         progress: bool = False) -> dict[int, SizeError]:
    """Per ``|M|`` (required mandatory nodes), the relative error of the model's value
    against the exact optimum; missions whose optimum is 0 or infinite are left out.
    ``progress``: the exact optima (exponential in ``|M|``) counted on stderr."""
    from maneuver.progress import Progress

    dist = shortest_paths(graph).dist
    by_size: dict[int, list[float]] = {}
    states, optima, sizes = [], [], []
    bar = Progress(len(missions), "evaluation (exact optima)", enabled=progress)
    for mission in missions:
        required = mission.required_indices.tolist()
        optimum = exact_value(dist, mission.start_index, mission.dest_index, required)
        bar.advance(note=f"|M| {len(required)}")
        if not math.isfinite(optimum) or optimum <= 0:
            continue
        mask = np.zeros(graph.n, bool)
        mask[required] = True
        states.append((mission.start_index, mission.dest_index, mask))
        optima.append(optimum)
        sizes.append(len(required))
    bar.close()
    if not states:
        return {}
    batch = StateBatch(np.array([s[0] for s in states], np.int32),
                       np.array([s[1] for s in states], np.int32),
                       np.stack([s[2] for s in states]))
    predicted = np.asarray(model.predict(batch), dtype=np.float64).reshape(-1)
    errors = np.abs(predicted - np.array(optima)) / np.array(optima)
    for size, error in zip(sizes, errors.tolist(), strict=True):
        by_size.setdefault(size, []).append(error)
    return {size: SizeError(len(values), float(np.mean(values)), float(np.median(values)),
                            float(np.max(values)))
            for size, values in sorted(by_size.items())}
