"""``maneuver generate itinerary instances`` over several graphs, one job per graph.

Each graph's instances are drawn from the one seeded stream of its generator
(Algorithm 1, thesis §3.2.3.1, or the uniform draw of §4.3.2), so a graph gives the
same files whichever executor runs it and whatever other graphs share the batch;
jobs are independent and run on the executor the command line names.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from maneuver.errors import InputError
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.io import write_instance, write_mission
from maneuver.problems.itinerary.model import Graph


@dataclass(frozen=True)
class InstanceJob:
    """Everything one graph's generation needs (picklable: graphs pickle as arrays)."""

    graph: Graph
    source: str
    method: str
    gamma: int
    count: int
    mandatory: int
    seed: int
    missions: bool
    output: Path


def generate_for_graph(job: InstanceJob) -> tuple[str, int]:
    """Draw one graph's missions and write them; returns ``(folder, how many)``."""
    try:
        if job.method == "algorithm1":
            missions = generators.algorithm1_instances(job.graph, job.gamma, job.mandatory,
                                                       seed=job.seed)
        else:
            missions = generators.uniform_instances(job.graph, job.count, job.mandatory,
                                                    seed=job.seed)
    except ValueError as exc:
        raise InputError(str(exc), source=job.source, field="--mandatory",
                         value=job.mandatory) from exc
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
