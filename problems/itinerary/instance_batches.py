"""``maneuver generate itinerary instances`` over several graphs, one job per graph.

Each graph's instances are drawn from the one seeded stream of its generator
(Algorithm 1, thesis §3.2.3.1, or the uniform draw of §4.3.2), so a graph gives the
same files whichever executor runs it and whatever other graphs share the batch;
jobs are independent and run on the executor the command line names.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from maneuver.errors import InputError
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.formats.io import write_instance, write_mission
from maneuver.problems.itinerary.model import Graph

#: Algorithm 1 writes at most this many instances per graph unless ``--count`` caps
#: it lower or ``--all`` lifts the limit (an 800-node graph gives ~22,600 instances).
MAX_ALGORITHM1_INSTANCES = 10_000

#: How many instances the uniform draw makes when ``--count`` is not given.
DEFAULT_UNIFORM_COUNT = 10


@dataclass(frozen=True)
class InstanceJob:
    """Everything one graph's generation needs (picklable: graphs pickle as arrays).

    ``count``: uniform, how many (``None``: :data:`DEFAULT_UNIFORM_COUNT`); Algorithm
    1, a cap on how many are written, longest pairs first (``None``: all, refused
    above :data:`MAX_ALGORITHM1_INSTANCES` unless ``write_all``)."""

    graph: Graph
    source: str
    method: str
    gamma: int
    count: int | None
    mandatory: int
    seed: int
    missions: bool
    output: Path
    write_all: bool = False
    excluded_nodes: int = 0
    excluded_edges: int = 0
    max_crossings: int | None = None


def generate_for_graph(job: InstanceJob) -> tuple[str, int]:
    """Draw one graph's missions and write them; returns ``(folder, how many)``."""
    try:
        if job.method == "algorithm1":
            missions = generators.algorithm1_instances(job.graph, job.gamma, job.mandatory,
                                                       seed=job.seed,
                                                       max_instances=job.count)
        else:
            count = DEFAULT_UNIFORM_COUNT if job.count is None else job.count
            missions = generators.uniform_instances(job.graph, count, job.mandatory,
                                                    seed=job.seed)
    except ValueError as exc:
        raise InputError(str(exc), source=job.source, field="--mandatory",
                         value=job.mandatory) from exc
    if job.method == "algorithm1":
        if job.count is not None:
            missions = missions[:job.count]
        elif not job.write_all and len(missions) > MAX_ALGORITHM1_INSTANCES:
            raise InputError(
                f"Algorithm 1 would write {len(missions)} instances, more than "
                f"{MAX_ALGORITHM1_INSTANCES}: cap them with --count N or pass --all",
                source=job.source, field="--count", value=None)
    if job.excluded_nodes or job.excluded_edges or job.max_crossings is not None:
        try:  # a stream of its own: the same missions with and without constraints
            missions = generators.with_route_constraints(
                missions, np.random.default_rng([job.seed, 1]),
                excluded_nodes=job.excluded_nodes,
                excluded_edges=job.excluded_edges, max_crossings=job.max_crossings)
        except ValueError as exc:
            raise InputError(str(exc), source=job.source, field="--exclude-nodes",
                             value=job.excluded_nodes) from exc
    job.output.mkdir(parents=True, exist_ok=True)
    for number, mission in enumerate(missions):
        name = f"{'mission' if job.missions else 'instance'}-{number:05d}.json"
        if job.missions:
            write_mission(mission, job.output / name)
        else:
            write_instance(mission, job.output / name)
    return str(job.output), len(missions)


def output_folders(graphs: list[Path], output: Path) -> list[Path]:
    """``output`` itself for one graph; ``output/<graph file stem>`` for several (two
    graphs with one stem are refused rather than written into one folder)."""
    if len(graphs) == 1:
        return [output]
    stems = [path.stem for path in graphs]
    for stem in stems:
        if stems.count(stem) > 1:
            raise InputError("two graph files share a name; their instances would share "
                             "a folder", field="--graph", value=stem)
    return [output / stem for stem in stems]
