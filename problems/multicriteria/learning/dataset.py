"""The training data of autonomous feasibility: random missions driven under random
weathers, one row per traversed edge (thesis §5.2.1).

For each mission a weather is drawn (:func:`~..weather.random_weather`), a start node,
and a path: the shortest path to a random destination (``walk="shortest"``), a random
walk of 1 to ``max_walk_steps`` edges (``"random"``), or either with even odds
(``"mixed"``, the default: shortest paths alone would cover the edges a planner
favours and leave the others unseen).  The path is driven by the simulator
(:func:`~..simulator.drive_edges`) and every traversal becomes a row: the features
``(rain, fog, wind, max_slope, distance)`` and the label ``success`` (1: crossed
autonomously, 0: a human had to drive; §5.2.1 stores ``y_i = 0`` for the edges of
``Q``).

The data set is a folder that grows batch by batch, in plain text (no pickle):

- ``dataset.json``: what the rows are (terrain fingerprint and traits digest, seed,
  missions per batch, walk, longest walk); a rerun with other parameters is refused;
- ``rows.csv``: the rows, columns :data:`COLUMNS`;
- ``batches.csv``: one line ``batch,rows,end`` per finished batch, written after its
  rows are flushed and synced (``end``: the size of ``rows.csv`` once they are in).

Why this shape: a batch is ``missions_per_batch`` missions drawn from the generator
``[seed, 2, batch]`` alone, so batches are independent jobs for the executor, in any
order, and a rerun makes only the batches missing from ``batches.csv``; rows beyond
the last ``end`` (a batch interrupted while written) are cut off before the rerun
appends, so an interruption loses at most the batches in flight, and no row is ever
written twice.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.sparse.csgraph import dijkstra

from maneuver.errors import InputError
from maneuver.executors import job_outputs
from maneuver.json_data import no_duplicate_keys
from maneuver.plugins.learning.atomic import write_atomically
from maneuver.problems.itinerary.paths.path_table import trace_path
from maneuver.problems.multicriteria.simulator import drive_edges
from maneuver.problems.multicriteria.terrain import Terrain
from maneuver.problems.multicriteria.weather import random_weather
from maneuver.progress import Progress

FEATURES = ("rain", "fog", "wind", "max_slope", "distance")
COLUMNS = ("batch", "mission", "step", "edge", *FEATURES, "success")
WALKS = ("shortest", "random", "mixed")
FORMAT = "maneuver-feasibility-data"
VERSION = 1
META_FILE, ROWS_FILE, BATCHES_FILE = "dataset.json", "rows.csv", "batches.csv"
BATCH_COLUMNS = ("batch", "rows", "end")


def traits_digest(terrain: Terrain) -> str:
    """SHA-256 (16 hex) of the slopes and hidden traits: a data set is bound to them."""
    digest = hashlib.sha256(b"maneuver.terrain.traits.v1\0")
    for array, dtype in ((terrain.max_slope, "<f8"), (terrain.surface, "<i1"),
                         (terrain.cover, "<i1"), (terrain.roughness, "<f8")):
        digest.update(np.asarray(array).astype(dtype).tobytes())
    return digest.hexdigest()[:16]


@dataclass(frozen=True)
class BatchJob:
    """One batch of missions: a picklable job for any executor."""

    terrain: Terrain
    seed: int
    batch: int
    missions: int
    walk: str
    max_walk_steps: int


def _path(terrain: Terrain, rng: np.random.Generator, walk: str, max_steps: int,
          adjacency: Any) -> list[int]:
    """Node indices of one mission's path (at least one edge when the graph has one)."""
    graph = terrain.graph
    start = int(rng.integers(graph.n))
    if walk == "mixed":
        walk = "shortest" if rng.random() < 0.5 else "random"
    if walk == "shortest" and graph.n > 1:
        dest = int(rng.integers(graph.n - 1))
        dest += dest >= start
        dist, pred = dijkstra(adjacency, indices=start, return_predecessors=True)
        if np.isfinite(dist[dest]):
            return trace_path(pred, start, dest)
    nodes = [start]
    for _ in range(int(rng.integers(1, max_steps + 1))):
        neighbours = graph.neighbours(nodes[-1])
        if not neighbours.size:
            break
        nodes.append(int(neighbours[rng.integers(neighbours.size)]))
    return nodes


def run_batch(job: BatchJob) -> tuple[int, str, int]:
    """``(batch, CSV text of its rows, row count)``: the missions of one batch driven."""
    rng = np.random.default_rng([job.seed, 2, job.batch])
    terrain = job.terrain
    adjacency = terrain.graph.adjacency_matrix()
    lines = []
    for mission in range(job.missions):
        weather = random_weather(rng)
        nodes = _path(terrain, rng, job.walk, job.max_walk_steps, adjacency)
        edges = np.array([terrain.edge_index(a, b) for a, b in itertools.pairwise(nodes)],
                         dtype=np.int64)
        _, _, successes = drive_edges(terrain, edges, weather, rng)
        head = f"{job.batch},{mission},"
        tail = f"{weather.rain:g},{weather.fog:g},{weather.wind:g}"
        for step, (k, ok) in enumerate(zip(edges.tolist(), successes.tolist(), strict=True)):
            lines.append(f"{head}{step},{k},{tail},{float(terrain.max_slope[k])!r},"
                         f"{float(terrain.distance[k])!r},{int(ok)}\n")
    return job.batch, "".join(lines), len(lines)


@dataclass(frozen=True)
class GenerationReport:
    """What :func:`generate_dataset` did: rows and batches in the folder now, those made
    by this run, and the seconds this run took."""

    folder: Path
    rows: int
    batches: int
    new_rows: int
    new_batches: int
    seconds: float

    @property
    def rows_per_second(self) -> float:
        return self.new_rows / self.seconds if self.seconds > 0 else 0.0


def _write_synced(path: Path, text: str, mode: str = "a") -> None:
    with path.open(mode, encoding="utf-8", newline="") as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())


def _read_meta(folder: Path) -> dict[str, Any] | None:
    path = folder / META_FILE
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"), object_pairs_hook=no_duplicate_keys)
    except (OSError, ValueError) as exc:
        raise InputError(f"not a readable data set description ({exc})",
                         source=str(path)) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise InputError(f"not a feasibility data set (expected format {FORMAT!r})",
                         source=str(path), field="format")
    if data.get("version") != VERSION:
        raise InputError(f"data set version {data.get('version')!r} is not {VERSION}",
                         source=str(path), field="version")
    return data


def _cut_torn_line(path: Path) -> None:
    """Drop a last line without its line break (written while interrupted)."""
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        with path.open("r+b") as handle:
            handle.truncate(data.rfind(b"\n") + 1)
            os.fsync(handle.fileno())


def committed_batches(folder: Path) -> tuple[dict[int, int], int]:
    """``({batch: rows}, end)`` of the batches listed in ``batches.csv``: ``end`` is the
    size of ``rows.csv`` holding exactly their rows (a torn last line is ignored)."""
    path = folder / BATCHES_FILE
    rows_path = folder / ROWS_FILE
    header = ",".join(COLUMNS) + "\n"
    if not path.exists():
        return {}, len(header)
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines.pop()  # written while interrupted: its batch is not committed
    if not lines:
        return {}, len(header)
    if lines[0].strip() != ",".join(BATCH_COLUMNS):
        raise InputError(f"expected the header {','.join(BATCH_COLUMNS)}", source=str(path))
    done: dict[int, int] = {}
    end = len(header)
    for number, line in enumerate(lines[1:], start=2):
        try:
            batch, count, stop = (int(part) for part in line.strip().split(","))
        except ValueError:
            raise InputError(f"line {number} is not batch,rows,end", source=str(path),
                             value=line.strip()) from None
        if batch in done or stop < end or count < 0:
            raise InputError(f"line {number}: batch listed twice or rows out of order",
                             source=str(path), value=line.strip())
        done[batch] = count
        end = stop
    size = rows_path.stat().st_size if rows_path.exists() else 0
    if done and size < end:
        raise InputError(f"{ROWS_FILE} holds {size} bytes, {BATCHES_FILE} says {end}: the "
                         "data set is damaged; move it away", source=str(rows_path))
    return done, end


def generate_dataset(terrain: Terrain, folder: str | os.PathLike[str], *, batches: int,
                     missions_per_batch: int, seed: int, walk: str = "mixed",
                     max_walk_steps: int = 20, executor: Any = None, progress: bool = True,
                     terrain_name: str = "") -> GenerationReport:
    """Make the batches ``0..batches-1`` missing from ``folder`` (module docstring) on
    ``executor`` (``None``: in this process), with a progress line on stderr."""
    if walk not in WALKS:
        raise InputError(f"unknown walk; known: {', '.join(WALKS)}", field="walk", value=walk)
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    meta = {"format": FORMAT, "version": VERSION, "terrain": terrain.fingerprint(),
            "traits": traits_digest(terrain), "terrain_name": terrain_name, "seed": int(seed),
            "missions_per_batch": int(missions_per_batch), "walk": walk,
            "max_walk_steps": int(max_walk_steps), "features": list(FEATURES),
            "label": "success"}
    found = _read_meta(out)
    if found is None:
        text = json.dumps(meta, indent=1) + "\n"
        write_atomically(out / META_FILE, lambda stream: stream.write(text.encode("utf-8")))
    else:
        for key, value in meta.items():
            if key != "terrain_name" and found.get(key) != value:
                raise InputError(f"the data set was made with {key} {found.get(key)!r}, "
                                 f"now {value!r}; choose another data folder or the "
                                 "original options", source=str(out / META_FILE),
                                 field=key)
    done, end = committed_batches(out)
    rows_path = out / ROWS_FILE
    if not done:  # nothing committed yet: start from the headers alone
        _write_synced(rows_path, ",".join(COLUMNS) + "\n", mode="w")
        _write_synced(out / BATCHES_FILE, ",".join(BATCH_COLUMNS) + "\n", mode="w")
    else:
        _cut_torn_line(out / BATCHES_FILE)
    if done and rows_path.stat().st_size > end:
        with rows_path.open("r+b") as handle:  # the rows of a batch not committed
            handle.truncate(end)
            os.fsync(handle.fileno())
    todo = [BatchJob(terrain, int(seed), b, int(missions_per_batch), walk, int(max_walk_steps))
            for b in range(batches) if b not in done]
    started = time.perf_counter()
    new_rows = 0
    with Progress(len(todo), "feasibility data (batches)", enabled=progress) as bar, \
            job_outputs(executor, run_batch, todo, label="feasibility data") as outputs:
        for _, (batch, text, count) in outputs:
            _write_synced(rows_path, text)
            end += len(text.encode("utf-8"))
            _write_synced(out / BATCHES_FILE, f"{batch},{count},{end}\n")
            done[batch] = count
            new_rows += count
            bar.advance(note=f"{sum(done.values())} rows")
    seconds = time.perf_counter() - started
    if progress and todo:
        print(f"feasibility data: {new_rows} rows in {len(todo)} batches, {seconds:.1f} s",
              file=sys.stderr, flush=True)
    return GenerationReport(folder=out, rows=sum(done.values()), batches=len(done),
                            new_rows=new_rows, new_batches=len(todo), seconds=seconds)


@dataclass(frozen=True)
class Dataset:
    """The committed rows of a data folder, sorted by ``(batch, mission, step)``:
    ``features`` (``rows x 5``, :data:`FEATURES` order), ``labels`` (0/1) and the
    mission of every row (``batch * missions_per_batch + mission``, for a split that
    keeps a mission's rows together)."""

    features: np.ndarray
    labels: np.ndarray
    missions: np.ndarray
    meta: dict[str, Any]

    def __len__(self) -> int:
        return int(self.labels.size)

    def digest(self) -> str:
        """SHA-256 (16 hex) of the rows: a training resume file is bound to them."""
        digest = hashlib.sha256(b"maneuver.feasibility.data.v1\0")
        digest.update(self.features.astype("<f8").tobytes())
        digest.update(self.labels.astype("<i1").tobytes())
        digest.update(self.missions.astype("<i8").tobytes())
        return digest.hexdigest()[:16]


def load_dataset(folder: str | os.PathLike[str]) -> Dataset:
    """The committed rows of ``folder`` (rows past the last committed batch ignored)."""
    out = Path(folder)
    meta = _read_meta(out)
    if meta is None:
        raise InputError("no feasibility data set here (no dataset.json)", source=str(out))
    _, end = committed_batches(out)
    rows_path = out / ROWS_FILE
    with rows_path.open("rb") as handle:
        text = handle.read(end).decode("utf-8")
    lines = text.splitlines()
    if not lines or lines[0] != ",".join(COLUMNS):
        raise InputError(f"expected the header {','.join(COLUMNS)}", source=str(rows_path))
    if len(lines) == 1:
        table = np.zeros((0, len(COLUMNS)))
    else:
        try:
            table = np.loadtxt(lines[1:], delimiter=",", dtype=np.float64, ndmin=2)
        except ValueError as exc:
            raise InputError(f"rows that are not numbers ({exc})", source=str(rows_path)) \
                from None
    order = np.lexsort((table[:, 2], table[:, 1], table[:, 0]))
    table = table[order]
    missions = (table[:, 0].astype(np.int64) * int(meta["missions_per_batch"])
                + table[:, 1].astype(np.int64))
    return Dataset(features=np.ascontiguousarray(table[:, 4:9], dtype=np.float64),
                   labels=table[:, 9].astype(np.int64), missions=missions, meta=meta)
