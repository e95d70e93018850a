"""The dask executor on a LocalCluster of 2 workers: the same results as ``local``, a dying
worker retried, interruption, and both benchmarks giving the rows they give on ``local``."""

from __future__ import annotations

import csv
import multiprocessing
import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed", reason="needs the 'dist' extra: pip install 'maneuver[dist]'")

import cloudpickle  # comes with distributed

from maneuver.cli.main import main
from maneuver.errors import ConfigError, InputError
from maneuver.executors import JobLostError
from maneuver.plugins.executors.dask_executor import (
    DaskExecutor,
    DaskExecutorConfig,
)
from maneuver.plugins.executors.local import LocalExecutor, LocalExecutorConfig
from maneuver.problems.itinerary import generators
from maneuver.testing import check_interrupted_batch_keeps_rows

# The workers are fresh processes that cannot import this test module by name.
cloudpickle.register_pickle_by_value(sys.modules[__name__])


@pytest.fixture(scope="module")
def dask_executor():
    """One LocalCluster of 2 workers for the module (starting one costs seconds)."""
    with DaskExecutor(DaskExecutorConfig(workers=2, progress=False)) as executor:
        yield executor


def seeded_job(seed: int) -> tuple[str, list[float]]:
    """A seeded computation: a terrain graph's fingerprint and random draws."""
    graph = generators.terrain_graph(12, seed=seed)
    return graph.fingerprint(), np.random.default_rng(seed).random(3).tolist()


def test_same_seeded_jobs_give_the_same_results_as_local(dask_executor):
    seeds = list(range(8))
    local = LocalExecutor(LocalExecutorConfig(workers=2, progress=False))
    assert dask_executor.map(seeded_job, seeds) == local.map(seeded_job, seeds)
    assert dict(dask_executor.imap_unordered(seeded_job, seeds)) == dict(
        enumerate(local.map(seeded_job, seeds)))


def die_once(job: tuple[int, str]) -> int:
    """Every attempt of a job appends to ``<folder>/<job>``; job 3 kills its worker on
    its first attempt."""
    number, folder = job
    attempts = Path(folder) / str(number)
    with attempts.open("a") as handle:
        handle.write("attempt\n")
    if number == 3 and attempts.read_text().count("attempt") == 1:
        os._exit(1)
    time.sleep(0.02)
    return number * number


def test_a_dying_worker_loses_only_its_job_which_is_retried(dask_executor, tmp_path):
    outputs = dask_executor.map(die_once, [(i, str(tmp_path)) for i in range(10)])
    assert outputs == [i * i for i in range(10)]
    attempts = {i: (tmp_path / str(i)).read_text().count("attempt") for i in range(10)}
    assert attempts[3] == 2  # the job that killed its worker: retried once
    # any other job ran once, or twice when its finished output was still in the dead
    # worker's memory (Dask recomputes it; that is no failed attempt of that job)
    assert all(attempts[i] in (1, 2) for i in range(10) if i != 3)


def always_die(number: int) -> int:
    if number == 1:
        os._exit(1)
    return number


def test_a_job_that_kills_its_worker_twice_is_named(dask_executor):
    with pytest.raises(JobLostError, match="job 1 of 4 killed its Dask worker"):
        dask_executor.map(always_die, range(4))
    assert dask_executor.map(seeded_job, [0]) == [seeded_job(0)]  # the cluster recovered


def slow_square(x: int) -> int:
    time.sleep(0.05)
    return x * x


def test_closing_the_generator_cancels_the_rest(dask_executor):
    outputs = dask_executor.imap_unordered(slow_square, range(40))
    first = [next(outputs), next(outputs)]
    outputs.close()
    assert all(out == i * i for i, out in first)
    assert dask_executor.map(slow_square, range(3)) == [0, 1, 4]


def test_an_interrupted_batch_keeps_its_rows_and_stops_its_cluster(tmp_path):
    before = set(multiprocessing.active_children())
    executor = DaskExecutor(DaskExecutorConfig(workers=2, progress=False))
    assert check_interrupted_batch_keeps_rows(executor, tmp_path / "out.csv") == 2
    assert set(multiprocessing.active_children()) <= before


# -- the acceptance: both benchmarks on dask give the rows they give on local -----

def bench_rows(name: str, out: Path, *argv: str) -> list[dict[str, str]]:
    assert main(["bench", name, "--out", str(out), *argv]) == 0
    with (out / f"{name}.csv").open(newline="") as handle:
        return list(csv.DictReader(handle))


def without_timing(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    return sorted(({k: v for k, v in row.items() if k != "seconds"} for row in rows),
                  key=lambda row: sorted(row.items()))


DASK = ("--executor", "dask", "--executor-option", "workers=2")


def test_bench_itinerary_gives_the_same_rows_on_dask(tmp_path):
    argv = ("--tables", "A", "--per-size", "1", "--stacks", "itinerary/dp,itinerary/bnb",
            "--time-limit", "60")
    local = bench_rows("itinerary", tmp_path / "local", *argv)
    dask = bench_rows("itinerary", tmp_path / "dask", *argv, *DASK)
    assert len(local) == 10 and {row["status"] for row in local} == {"optimal"}
    assert without_timing(dask) == without_timing(local)


def test_bench_dtnu_gives_the_same_rows_on_dask(tmp_path):
    from maneuver.problems.dtnu import bench

    try:
        bench.benchmark_directory()
    except InputError as error:
        pytest.skip(f"the thesis' DTNU benchmarks are not here: {error}")
    argv = ("--benchmarks", "B1", "--sample", "2", "--time-limit", "10")
    local = bench_rows("dtnu", tmp_path / "local", *argv)
    dask = bench_rows("dtnu", tmp_path / "dask", *argv, *DASK)
    assert len(local) == 2
    assert without_timing(dask) == without_timing(local)


def test_an_address_connects_to_a_running_scheduler_and_leaves_it_running(dask_executor):
    remote = DaskExecutor(DaskExecutorConfig(address=dask_executor.address, progress=False))
    assert remote.map(seeded_job, [1, 2]) == [seeded_job(1), seeded_job(2)]
    assert dask_executor.map(slow_square, [2]) == [4]  # still up


def test_an_unreachable_scheduler_is_a_config_error():
    import dask

    executor = DaskExecutor(DaskExecutorConfig(address="tcp://127.0.0.1:9", progress=False))
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}), \
            pytest.raises(ConfigError, match=r"executor\.address.*cannot reach"):
        executor.map(slow_square, [1])
