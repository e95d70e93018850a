"""Training examples from an exact solver as teacher (thesis §3.2.3).

Algorithm 1 instances (:func:`~maneuver.problems.itinerary.generators.algorithm1_instances`,
``gamma`` instances per kept ``(start, dest)`` pair and ``delta`` mandatory nodes, for
each ``delta`` asked) are solved by an exact stack (``itinerary/bnb`` by default) with
3 seconds each, as in the thesis; an instance whose optimality is not proven in that
time is discarded and counted (Table 3.1: generated vs optimally solved per ``|M|``).

Each optimal walk ``start = v_0, v_1, ..., v_q = dest`` is split by Lemma 1: for every
``v_i`` before ``dest`` the sub-instance ``(v_i, dest, R_i)``, ``R_i`` the mandatory
nodes not visited in ``v_0..v_i``, is solved optimally by the rest of the walk, so it
gives one example: ``first_step = v_{i+1}`` (the first-node label of §3.2),
``next_mandatory`` the first node of ``R_i`` met after ``v_i`` (the label of
§3.3.2), ``value`` the cost of ``v_i..v_q`` (§4.2).  ``i = 0`` is the root example.
The values must not increase along the walk and the root's must equal the solver's
objective; both are checked (a failure is a solver bug, raised as ``AssertionError``).

The instances are cut into batches; each batch is one picklable job for the executor
(``local``, ``dask``), and, with ``out_dir``, each finished batch's examples are
written at once as ``shard-00000.npz``... (atomically, with the batch's counters and
the generation parameters).  A rerun with the same parameters reads the shards
present (verifying them) and solves only the missing batches, so an interruption
loses at most the batches in flight; a shard made with other parameters is refused.
"""

from __future__ import annotations

import itertools
import json
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.learning.examples import ExampleSet
from maneuver.problems.itinerary.model import Graph, Mission

__all__ = ["DEFAULT_BATCH_SIZE", "TeacherBatch", "TeacherData", "format_table",
           "shard_path", "solve_batch", "teacher_examples", "walk_examples"]

DEFAULT_BATCH_SIZE = 64
SHARD_PATTERN = "shard-{:05d}.npz"


def shard_path(out_dir: Path, number: int) -> Path:
    """The file of batch ``number`` in ``out_dir``."""
    return Path(out_dir) / SHARD_PATTERN.format(number)


@dataclass(frozen=True)
class TeacherBatch:
    """One job: instances (as index triples) to solve on ``graph`` with ``stack``.

    ``first_instance`` numbers the batch's first instance in the whole run; it is
    the example group of the root instance (:meth:`ExampleSet.split`).
    """

    graph: Graph
    stack: str
    time_limit: float
    first_instance: int
    instances: tuple[tuple[int, int, tuple[int, ...]], ...]


@dataclass
class TeacherData:
    """What :func:`teacher_examples` made: the examples and Table 3.1's counts."""

    examples: ExampleSet
    generated: dict[int, int]
    solved: dict[int, int]
    shards_written: int = 0
    shards_reused: int = 0
    seconds: float = 0.0
    solve_seconds: float = 0.0

    def table(self) -> str:
        """Table 3.1's layout: instances generated and optimally solved per ``|M|``."""
        return format_table(self.generated, self.solved)


def format_table(generated: dict[int, int], solved: dict[int, int]) -> str:
    """``|M|`` columns, rows "generated" and "optimally solved" with their totals."""
    sizes = sorted(generated)
    width = max([6, *(len(str(generated[k])) + 1 for k in sizes)])
    head = "Mandatory nodes #:".ljust(26) + "".join(str(k).rjust(width) for k in sizes)
    rows = [head]
    for label, counts in (("generated", generated), ("optimally solved", solved)):
        total = sum(counts.get(k, 0) for k in sizes)
        rows.append(f"{label} ({total}):".ljust(26)
                    + "".join(str(counts.get(k, 0)).rjust(width) for k in sizes))
    return "\n".join(rows)


# -- the worker side ------------------------------------------------------------------

_stacks: dict[tuple[str, float], Any] = {}


def _stack(name: str, time_limit: float) -> Any:
    """The stack ``name`` with a ``time_limit`` budget, built once per process."""
    key = (name, time_limit)
    if key not in _stacks:
        from maneuver.budget import Budget
        from maneuver.plugin_host import build_plugin_host
        from maneuver.stack import load_stack

        _stacks[key] = load_stack(name, build_plugin_host(), budget=Budget(time_limit=time_limit))
    return _stacks[key]


def _arc_costs(graph: Graph) -> dict[tuple[int, int], float]:
    """Cheapest weight of each arc ``(u, v)``."""
    costs: dict[tuple[int, int], float] = {}
    for u, v, w in zip(graph.arc_tails.tolist(), graph.arc_heads.tolist(),
                       graph.arc_weights.tolist(), strict=True):
        if w < costs.get((u, v), float("inf")):
            costs[(u, v)] = w
    return costs


def walk_examples(walk: Sequence[int], required: Sequence[int],
                  arc_costs: dict[tuple[int, int], float]) -> dict[str, list[Any]]:
    """Lemma 1 on one optimal walk (node indices ``start .. dest``): one example per
    walk node before ``dest`` (see the module docstring), as lists of fields.

    A walk node equal to ``dest`` with nothing left is the termination state, not an
    instance, and gives no example (the walk then only continues through zero-cost
    arcs).
    """
    walk = [int(v) for v in walk]
    dest = walk[-1]
    steps = [arc_costs[(a, b)] for a, b in itertools.pairwise(walk)]
    suffix = [0.0] * len(walk)
    for i in range(len(walk) - 2, -1, -1):
        suffix[i] = suffix[i + 1] + steps[i]
    remaining = set(int(m) for m in required)
    remaining.discard(walk[0])
    # first position > i at which each node appears
    next_seen: list[dict[int, int]] = [{} for _ in walk]
    later: dict[int, int] = {}
    for i in range(len(walk) - 1, -1, -1):
        next_seen[i] = dict(later)
        later[walk[i]] = i
    fields: dict[str, list[Any]] = {"current": [], "remaining": [], "next_mandatory": [],
                                    "first_step": [], "value": []}
    for i in range(len(walk) - 1):
        node = walk[i]
        remaining.discard(node)
        if node == dest and not remaining:
            break
        upcoming = next_seen[i]
        if remaining:
            missing = [m for m in remaining if m not in upcoming]
            if missing:
                raise AssertionError(f"walk never visits mandatory node {missing[0]}")
            nxt = min(remaining, key=lambda m: upcoming[m])
        else:
            nxt = -1
        fields["current"].append(node)
        fields["remaining"].append(sorted(remaining))
        fields["next_mandatory"].append(nxt)
        fields["first_step"].append(walk[i + 1])
        fields["value"].append(suffix[i])
    values = fields["value"]
    if any(b > a + 1e-9 * max(1.0, abs(a)) for a, b in itertools.pairwise(values)):
        raise AssertionError("walk suffix costs increase along the walk")
    return fields


def solve_batch(batch: TeacherBatch) -> dict[str, Any]:
    """Solve one batch and split its optimal walks (runs in an executor's worker).

    Returns plain arrays (the examples) and per-``|M|`` counters.
    """
    graph = batch.graph
    stack = _stack(batch.stack, batch.time_limit)
    arc_costs = _arc_costs(graph)
    ids, index = graph.node_ids, graph.index
    columns: dict[str, list[Any]] = {"current": [], "dest": [], "remaining": [],
                                     "next_mandatory": [], "first_step": [], "value": [],
                                     "group": []}
    generated: dict[int, int] = {}
    solved: dict[int, int] = {}
    seconds = 0.0
    for offset, (start, dest, mandatory) in enumerate(batch.instances):
        mission = Mission(graph, ids[start], ids[dest], tuple(ids[m] for m in mandatory))
        size = len(mandatory)
        generated[size] = generated.get(size, 0) + 1
        result = stack.solve(mission)
        seconds += float(result.stats.get("total_seconds", 0.0))
        if str(result.status) != "optimal":
            continue
        solved[size] = solved.get(size, 0) + 1
        walk = [index[node] for node in result.solution["path"]]
        if walk[0] != start or walk[-1] != dest:
            raise AssertionError(f"solver path runs {walk[0]}->{walk[-1]}, not {start}->{dest}")
        fields = walk_examples(walk, mission.required_indices.tolist(), arc_costs)
        if fields["value"] and abs(fields["value"][0] - float(result.objective)) > 1e-6 * max(
                1.0, abs(float(result.objective))):
            raise AssertionError(f"walk costs {fields['value'][0]}, the solver reported "
                                 f"{result.objective}")
        count = len(fields["current"])
        for key in ("current", "remaining", "next_mandatory", "first_step", "value"):
            columns[key].extend(fields[key])
        columns["dest"].extend([dest] * count)
        columns["group"].extend([batch.first_instance + offset] * count)
    mandatory = np.zeros((len(columns["current"]), graph.n), dtype=bool)
    for row, nodes in enumerate(columns["remaining"]):
        mandatory[row, nodes] = True
    sizes = sorted(generated)
    return {
        "current": np.array(columns["current"], dtype=np.int32),
        "dest": np.array(columns["dest"], dtype=np.int32),
        "mandatory": mandatory,
        "next_mandatory": np.array(columns["next_mandatory"], dtype=np.int32),
        "first_step": np.array(columns["first_step"], dtype=np.int32),
        "value": np.array(columns["value"], dtype=np.float64),
        "group": np.array(columns["group"], dtype=np.int64),
        "sizes": np.array(sizes, dtype=np.int64),
        "generated": np.array([generated[k] for k in sizes], dtype=np.int64),
        "solved": np.array([solved.get(k, 0) for k in sizes], dtype=np.int64),
        "solve_seconds": seconds,
    }


# -- the driver side ------------------------------------------------------------------

def _instances(graph: Graph, gamma: int, deltas: Sequence[int],
               seed: int) -> list[tuple[int, int, tuple[int, ...]]]:
    """Every Algorithm 1 instance of the run, in a fixed order (``delta`` by ``delta``,
    each from its own seeded stream ``(seed, delta)``)."""
    from maneuver.problems.itinerary.paths.shortest_paths import shortest_paths

    paths = shortest_paths(graph)
    index = graph.index
    instances = []
    for delta in deltas:
        rng = np.random.default_rng([int(seed), int(delta)])
        for mission in generators.algorithm1_instances(graph, gamma, int(delta), rng, sp=paths):
            instances.append((index[mission.start], index[mission.dest],
                              tuple(int(index[m]) for m in mission.mandatory)))
    return instances


def _parameters(graph: Graph, gamma: int, deltas: Sequence[int], seed: int, stack: str,
                time_limit: float, batch_size: int, number: int, count: int) -> str:
    """What a shard was made with (a JSON string stored in it and checked on resume)."""
    return json.dumps({"graph": graph.fingerprint(), "gamma": int(gamma),
                       "deltas": [int(d) for d in deltas], "seed": int(seed), "stack": stack,
                       "time_limit": float(time_limit), "batch_size": int(batch_size),
                       "shard": int(number), "instances": int(count)}, sort_keys=True)


def _output_set(graph: Graph, output: dict[str, Any]) -> ExampleSet:
    return ExampleSet(current=output["current"], dest=output["dest"],
                      mandatory=output["mandatory"], next_mandatory=output["next_mandatory"],
                      first_step=output["first_step"], value=output["value"],
                      group=output["group"], graph_fingerprint=graph.fingerprint(), n=graph.n,
                      source="teacher")


def _read_shard(path: Path, graph: Graph, parameters: str) -> tuple[ExampleSet, dict[str, Any]]:
    examples, extra = ExampleSet.load_with_extra(path, expected_fingerprint=graph.fingerprint())
    for key in ("parameters", "sizes", "generated", "solved", "solve_seconds"):
        if key not in extra:
            raise InputError("not a teacher shard: missing array", source=str(path),
                             field=f"extra_{key}")
    stored = extra["parameters"]
    if stored.shape != () or not np.issubdtype(stored.dtype, np.str_) or str(stored) != parameters:
        raise InputError("the shard was made with other parameters (graph, gamma, deltas, "
                         "seed, stack, time limit or batch size); use another folder",
                         source=str(path), field="extra_parameters")
    if examples.source != "teacher":
        raise InputError("not a teacher shard", source=str(path), field="source",
                         value=examples.source)
    sizes, generated, solved = extra["sizes"], extra["generated"], extra["solved"]
    if not (sizes.shape == generated.shape == solved.shape and sizes.ndim == 1):
        raise InputError("counter arrays differ in shape", source=str(path), field="extra_sizes")
    return examples, {"sizes": sizes, "generated": generated, "solved": solved,
                      "solve_seconds": float(extra["solve_seconds"])}


def _batches(graph: Graph, instances: list[tuple[int, int, tuple[int, ...]]], stack: str,
             time_limit: float, batch_size: int) -> list[TeacherBatch]:
    """The run's instances cut into jobs of ``batch_size``, numbered in order."""
    return [TeacherBatch(graph, stack, float(time_limit), first,
                         tuple(instances[first:first + batch_size]))
            for first in range(0, len(instances), batch_size)]


def _reused_shards(folder: Path | None, graph: Graph, parameters: list[str]
                   ) -> tuple[dict[int, ExampleSet], dict[int, dict[str, Any]]]:
    """The examples and counters of the shards already in ``folder`` (checked to be
    made with ``parameters``), by batch number: a rerun solves only the others."""
    pieces: dict[int, ExampleSet] = {}
    counters: dict[int, dict[str, Any]] = {}
    if folder is not None:
        for number in range(len(parameters)):
            path = shard_path(folder, number)
            if path.exists():
                pieces[number], counters[number] = _read_shard(path, graph, parameters[number])
    return pieces, counters


def _solve_missing(graph: Graph, batches: list[TeacherBatch], parameters: list[str],
                   executor: Any, folder: Path | None, pieces: dict[int, ExampleSet],
                   counters: dict[int, dict[str, Any]], progress: bool,
                   stream: TextIO) -> int:
    """Solve the batches not in ``pieces`` (here or on ``executor``) under a progress
    bar, filling ``pieces`` and ``counters`` and writing each finished batch's shard to
    ``folder`` at once (an interruption loses only the batches in flight); the number
    of shards written."""
    from maneuver.progress import Progress

    todo = [number for number in range(len(batches)) if number not in pieces]
    bar = Progress(len(batches), "teacher batches", stream=stream, enabled=progress)
    if pieces:
        bar.advance(len(pieces), note=f"{len(pieces)} shards reused")
    written = 0
    try:
        if executor is None:
            outputs = ((position, solve_batch(batches[number]))
                       for position, number in enumerate(todo))
        else:
            outputs = executor.imap_unordered(solve_batch, [batches[n] for n in todo],
                                              label="teacher")
        for position, output in outputs:
            number = todo[position]
            examples = _output_set(graph, output)
            counters[number] = {key: output[key] for key in
                                ("sizes", "generated", "solved", "solve_seconds")}
            if folder is not None:
                examples.save(shard_path(folder, number), extra={
                    "parameters": np.array(parameters[number]),
                    "sizes": output["sizes"], "generated": output["generated"],
                    "solved": output["solved"],
                    "solve_seconds": np.array(output["solve_seconds"], dtype=np.float64)})
                written += 1
            pieces[number] = examples
            bar.advance()
    finally:
        bar.close()
    return written


def _table_counts(counters: dict[int, dict[str, Any]], deltas: Sequence[int]
                  ) -> tuple[dict[int, int], dict[int, int]]:
    """Table 3.1's counts summed over the batches: generated and solved per ``|M|``."""
    generated = {int(d): 0 for d in deltas}
    solved = {int(d): 0 for d in deltas}
    for counter in counters.values():
        for size, made, done in zip(counter["sizes"].tolist(), counter["generated"].tolist(),
                                    counter["solved"].tolist(), strict=True):
            generated[size] = generated.get(size, 0) + made
            solved[size] = solved.get(size, 0) + done
    return generated, solved


def teacher_examples(graph: Graph, *, gamma: int, deltas: Sequence[int], seed: int,
                     stack: str = "itinerary/bnb", time_limit: float = 3.0,
                     executor: Any = None, out_dir: str | Path | None = None,
                     progress: bool = True, batch_size: int = DEFAULT_BATCH_SIZE,
                     stream: TextIO | None = None) -> TeacherData:
    """Solve Algorithm 1 instances with ``stack`` and split them by Lemma 1 (§3.2.3).

    ``deltas`` lists the ``|M|`` values; ``gamma`` instances per kept pair and
    ``delta``.  Batches of ``batch_size`` instances run on ``executor`` (``None``:
    here, one after the other).  With ``out_dir`` each batch is a shard file written
    as it finishes and reused by a rerun (see the module docstring).  With
    ``progress`` the batches are counted on ``stream`` (stderr) and Table 3.1 is
    printed at the end.
    """
    if not deltas:
        raise ValueError("deltas must list at least one |M|")
    if batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size!r}")
    started = time.perf_counter()
    stream = stream if stream is not None else sys.stderr
    instances = _instances(graph, gamma, deltas, seed)
    batches = _batches(graph, instances, stack, time_limit, batch_size)
    parameters = [_parameters(graph, gamma, deltas, seed, stack, time_limit, batch_size,
                              number, len(batch.instances))
                  for number, batch in enumerate(batches)]
    folder = None if out_dir is None else Path(out_dir)
    pieces, counters = _reused_shards(folder, graph, parameters)
    reused = len(pieces)
    written = _solve_missing(graph, batches, parameters, executor, folder, pieces, counters,
                             progress, stream)
    generated, solved = _table_counts(counters, deltas)
    ordered = [pieces[number] for number in range(len(batches))]
    examples = (_concat_keeping_groups(ordered) if ordered
                else ExampleSet.empty(graph.n, graph.fingerprint(), "teacher"))
    data = TeacherData(examples, generated, solved, written, reused,
                       time.perf_counter() - started,
                       sum(c["solve_seconds"] for c in counters.values()))
    if progress:
        stream.write(data.table() + "\n")
        stream.flush()
    return data


def _concat_keeping_groups(sets: list[ExampleSet]) -> ExampleSet:
    """Concatenate shards whose groups are already the run's instance numbers."""
    merged = ExampleSet.concat(sets)
    return ExampleSet(**{**merged.arrays(),
                         "group": np.concatenate([s.group for s in sets])},
                      graph_fingerprint=merged.graph_fingerprint, n=merged.n, source="teacher")
