"""Self-supervised examples by backwards A* over the planning domain (thesis §3.3.3).

A planning state is an instance ``s = (start, dest, M)``; the termination states are
``F_i = (i, i, ∅)``.  Table 3.4 gives the predecessors ``s' = (start', dest, M')`` of
``s = (start, dest, M)``: an arc ``(start', start)`` of the graph, transition cost
its weight, ``s'`` not an end state, and either

- ``M' = M``, only if ``start' ∉ M`` (footnote [1]): moving into ``start`` removed
  nothing, or
- ``M' = M ∪ {start}``, only if ``start ≠ dest`` (footnote [2]): moving into
  ``start`` visited that mandatory node.

Both rules keep ``start' ∉ M'`` (for the second, ``start' ∉ M`` as for the first:
``start' ≠ start`` since graphs have no self loops), so every state is an instance
whose own start counts as visited, as a
:class:`~maneuver.problems.itinerary.model.Mission` does; a state whose start is
still "to visit" is never reached forward from an instance and is not generated.

Algorithm 2 runs, from every ``F_i``, uniform-cost search (A* with ``h = 0``) along
the predecessor rules, keeping per state ``g`` (cost to ``F_i``), ``a`` (the next
state on that path) and ``d`` (the first mandatory node that path visits); when a
shorter path to ``s'`` is found, ``a(s')`` and ``d(s')`` follow it (``d(s') = d(s)``
under rule [1], ``start`` under rule [2]).  A state is final when it is popped, so
its ``g`` is the optimal cost of the instance and ``d`` the first mandatory node of
an optimal order; each popped state with ``M ≠ ∅`` is an example.

"We only retain instances which are at least 4 planning states apart": read here as
*along a plan*.  The search builds a shortest-path tree of states rooted at ``F_i``
(the links ``a(.)``); a popped state is kept only when its depth in that tree (the
number of transitions of its plan to ``F_i``) is a multiple of ``min_separation``.
Two kept states of the same plan are then at least ``min_separation`` transitions
apart, so the set does not hold runs of near-identical instances (a state and its
one-step predecessor usually share the label ``d`` and differ in one feature),
while every plan length and every ``|M|`` stays represented, as the thesis wants
data "uniformly spread in the planning domain".  (Reading it as "depth at least 4"
would instead drop the short, easy instances which the recursive ordering of
§3.3.2.2 meets at its last steps.)  ``min_separation=1`` keeps every state.

States are Python ints ``M * n + start`` with ``M`` a bit mask over node indices;
``dest`` is fixed per search.  The budget (seconds) is split evenly over the
termination states; ``max_mandatory`` stops the growth of ``M`` there.  Directed
graphs work as well: predecessors follow arcs backwards.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from maneuver.problems.itinerary.learning.examples import ExampleSet
from maneuver.problems.itinerary.model import Graph

__all__ = ["BackwardsOutcome", "BackwardsSearch", "backwards_astar_examples",
           "masks_to_bool", "search_from_termination"]

_CHECK_EVERY = 1024


@dataclass(frozen=True)
class BackwardsSearch:
    """One termination state's job: picklable, so an executor may run it."""

    graph: Graph
    dest: int
    seconds: float | None
    max_mandatory: int | None
    min_separation: int
    max_states: int | None = None


@dataclass
class BackwardsOutcome:
    """Examples of one search, as plain lists and arrays (cheap to send back)."""

    dest: int
    current: np.ndarray
    masks: list[int]
    next_mandatory: np.ndarray
    first_step: np.ndarray
    value: np.ndarray
    stats: dict[str, Any] = field(default_factory=dict)


def _predecessor_lists(graph: Graph) -> list[list[tuple[int, float]]]:
    """``into[v]``: every arc ``(u, v)`` as ``(u, weight)``, cheapest first per tail."""
    into: list[list[tuple[int, float]]] = [[] for _ in range(graph.n)]
    for u, v, w in zip(graph.arc_tails.tolist(), graph.arc_heads.tolist(),
                       graph.arc_weights.tolist(), strict=True):
        into[v].append((u, w))
    return into


def search_from_termination(job: BackwardsSearch) -> BackwardsOutcome:
    """Algorithm 2 from ``F_dest`` within ``job.seconds`` (``None``: until OPEN is empty).

    Returns the kept popped states with a non-empty ``M``: ``current`` (their start),
    ``masks`` (``M``), ``next_mandatory`` (``d(s)``), ``first_step`` (start node of
    ``a(s)``) and ``value`` (``g(s)``).
    """
    graph, dest = job.graph, int(job.dest)
    n = graph.n
    into = _predecessor_lists(graph)
    bit = [1 << i for i in range(n)]
    limit = math.inf if job.max_mandatory is None else job.max_mandatory
    max_states = math.inf if job.max_states is None else job.max_states
    started = time.perf_counter()
    end = math.inf if job.seconds is None else started + job.seconds
    kept = _Kept([], [], [], [], [])
    popped, pushed, largest, complete = _uniform_cost(into, bit, n, dest, limit,
                                                      job.min_separation, max_states, end,
                                                      kept)
    seconds = time.perf_counter() - started
    return BackwardsOutcome(
        dest=dest, current=np.array(kept.currents, dtype=np.int32), masks=kept.masks,
        next_mandatory=np.array(kept.nexts, dtype=np.int32),
        first_step=np.array(kept.steps, dtype=np.int32),
        value=np.array(kept.values, dtype=np.float64),
        stats={"popped": popped, "pushed": pushed, "kept": len(kept.currents),
               "seconds": seconds, "max_mandatory": largest, "complete": complete})


@dataclass
class _Kept:
    """The examples of one search, column by column: start, ``M``, ``d``, ``a``, ``g``."""

    currents: list[int]
    masks: list[int]
    nexts: list[int]
    steps: list[int]
    values: list[float]


def _uniform_cost(into: list[list[tuple[int, float]]], bit: list[int], n: int, dest: int,
                  limit: float, separation: int, max_states: float, end: float,
                  kept: _Kept) -> tuple[int, int, int, bool]:
    """Uniform-cost search from ``F_dest`` along the predecessor rules of Table 3.4,
    appending every kept popped state to ``kept``; ``(popped, pushed, largest |M|
    popped, whether OPEN ran empty)``.  The clock (``end``) and ``max_states`` are
    polled every :data:`_CHECK_EVERY` pops."""
    root = dest  # M = 0, start = dest
    # per state: (g, a(s) as a state or -1 for F_i, d(s) or -1, depth in the tree a(.))
    info: dict[int, tuple[float, int, int, int]] = {root: (0.0, -1, -1, 0)}
    heap: list[tuple[float, int]] = [(0.0, root)]
    push, pop = heapq.heappush, heapq.heappop
    currents, masks, nexts = kept.currents, kept.masks, kept.nexts
    steps, values = kept.steps, kept.values
    popped = pushed = 0
    largest = 0
    complete = False
    while True:
        if not heap:
            complete = True
            break
        cost, state = pop(heap)
        g, parent, label, level = info[state]
        if cost > g:
            continue  # stale: a cheaper path was pushed later (g never drops once popped)
        popped += 1
        if popped % _CHECK_EVERY == 0 and (time.perf_counter() >= end or popped >= max_states):
            break
        mask, start = divmod(state, n)
        size = mask.bit_count()
        if mask:
            if level % separation == 0:
                currents.append(start)
                masks.append(mask)
                nexts.append(label)
                steps.append(parent % n)
                values.append(cost)
            if size > largest:
                largest = size
        level += 1
        grow = start != dest and size < limit
        bigger = (mask | bit[start]) * n
        same = mask * n
        for tail, weight in into[start]:
            if bit[tail] & mask:
                continue  # rule [1] needs start' ∉ M (and rule [2] keeps start' ∉ M')
            new_cost = cost + weight
            # rule [1]: M' = M; s' must not be an end state (tail == dest with M = ∅)
            if mask or tail != dest:
                previous = same + tail
                entry = info.get(previous)
                if entry is None or new_cost < entry[0]:
                    info[previous] = (new_cost, state, label, level)
                    push(heap, (new_cost, previous))
                    pushed += 1
            # rule [2]: M' = M ∪ {start}, only if start ≠ dest (never an end state)
            if grow:
                previous = bigger + tail
                entry = info.get(previous)
                if entry is None or new_cost < entry[0]:
                    info[previous] = (new_cost, state, start, level)
                    push(heap, (new_cost, previous))
                    pushed += 1
    return popped, pushed, largest, complete


def masks_to_bool(masks: Sequence[int], n: int) -> np.ndarray:
    """Bit masks (Python ints over node indices) -> a ``len(masks) x n`` bool array."""
    out = np.zeros((len(masks), n), dtype=bool)
    if not len(masks):
        return out
    if n <= 62:
        packed = np.array(masks, dtype=np.int64)
        return ((packed[:, None] >> np.arange(n, dtype=np.int64)) & 1).astype(bool)
    for row, mask in enumerate(masks):
        while mask:
            low = mask & -mask
            out[row, low.bit_length() - 1] = True
            mask ^= low
    return out


def _run_searches(jobs: list[BackwardsSearch], executor: Any,
                  progress: bool) -> list[BackwardsOutcome]:
    """The outcome of every job, in job order (here, or on ``executor``)."""
    from maneuver.executors import job_outputs
    from maneuver.progress import Progress

    outcomes: list[Any] = [None] * len(jobs)
    examples = 0
    with Progress(len(jobs), "backwards A* (termination states)", enabled=progress) as bar, \
            job_outputs(executor, search_from_termination, jobs,
                        label="backwards A*") as outputs:
        for index, outcome in outputs:
            outcomes[index] = outcome
            examples += int(outcome.current.size)
            bar.advance(note=f"{examples} examples")
    return outcomes


def backwards_astar_examples(graph: Graph, *, seconds: float | None = 60.0,
                             max_mandatory: int | None = None, min_separation: int = 4,
                             dests: Sequence[int] | None = None, executor: Any = None,
                             max_states_per_dest: int | None = None,
                             seconds_per_dest: float | None = None,
                             stats: dict[str, Any] | None = None,
                             progress: bool = False) -> ExampleSet:
    """Algorithm 2 from every termination state (or those of ``dests``): an ExampleSet.

    ``seconds`` is the total budget, split evenly across the termination states
    (``None``: each search runs until OPEN is empty, only sensible with
    ``max_mandatory`` on small graphs); ``seconds_per_dest`` caps each search too
    (the smaller of the two applies), as does ``max_states_per_dest`` (popped
    states).  Searches run on ``executor`` (one job per
    termination state) or here, one after the other.  Each termination state's
    examples form one group (see :meth:`ExampleSet.split`).  ``stats``, when given,
    receives the totals (popped states, kept examples, seconds, states per second,
    largest ``|M|`` reached).  ``progress``: a progress line on stderr counting the
    finished termination states and the examples so far.
    """
    if min_separation < 1:
        raise ValueError(f"min_separation must be >= 1, got {min_separation!r}")
    if seconds is not None and not seconds > 0:
        raise ValueError(f"seconds must be > 0, got {seconds!r}")
    if max_mandatory is not None and max_mandatory < 1:
        raise ValueError(f"max_mandatory must be >= 1, got {max_mandatory!r}")
    targets = list(range(graph.n)) if dests is None else [int(d) for d in dests]
    share = None if seconds is None else seconds / max(len(targets), 1)
    if seconds_per_dest is not None:
        if not seconds_per_dest > 0:
            raise ValueError(f"seconds_per_dest must be > 0, got {seconds_per_dest!r}")
        share = seconds_per_dest if share is None else min(share, seconds_per_dest)
    jobs = [BackwardsSearch(graph, dest, share, max_mandatory, min_separation,
                            max_states_per_dest) for dest in targets]
    started = time.perf_counter()
    outcomes = _run_searches(jobs, executor, progress)
    wall = time.perf_counter() - started
    pieces = []
    for number, outcome in enumerate(outcomes):
        count = outcome.current.size
        pieces.append(ExampleSet(
            current=outcome.current, dest=np.full(count, outcome.dest, np.int32),
            mandatory=masks_to_bool(outcome.masks, graph.n),
            next_mandatory=outcome.next_mandatory, first_step=outcome.first_step,
            value=outcome.value, graph_fingerprint=graph.fingerprint(), n=graph.n,
            source="backwards_astar", group=np.full(count, number, np.int64)))
    examples = (ExampleSet.concat(pieces) if pieces
                else ExampleSet.empty(graph.n, graph.fingerprint(), "backwards_astar"))
    if stats is not None:
        popped = sum(o.stats["popped"] for o in outcomes)
        search_seconds = sum(o.stats["seconds"] for o in outcomes)
        stats.update({
            "popped": popped, "pushed": sum(o.stats["pushed"] for o in outcomes),
            "examples": len(examples), "seconds": wall, "search_seconds": search_seconds,
            "states_per_second": popped / search_seconds if search_seconds else 0.0,
            "max_mandatory": max((o.stats["max_mandatory"] for o in outcomes), default=0),
            "complete": all(o.stats["complete"] for o in outcomes)})
    return examples
