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


# -- both benchmarks on dask give the rows they give on local -----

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
            "--time-limit", "60", "--references", "none")
    local = bench_rows("itinerary", tmp_path / "local", *argv)
    dask = bench_rows("itinerary", tmp_path / "dask", *argv, *DASK)
    assert len(local) == 10 and {row["status"] for row in local} == {"optimal"}
    assert without_timing(dask) == without_timing(local)


def test_bench_dtnu_gives_the_same_rows_on_dask(tmp_path):
    from maneuver.problems.dtnu.experiments import benchmark_data
    try:
        benchmark_data.benchmark_directory()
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


def test_an_unreachable_scheduler_is_a_config_error_after_the_timeout():
    executor = DaskExecutor(DaskExecutorConfig(address="tcp://127.0.0.1:9", timeout=0.5,
                                               progress=False))
    with pytest.raises(ConfigError, match=r"executor\.address.*cannot reach.*within 0\.5 s"):
        executor.map(slow_square, [1])


def test_an_unreachable_scheduler_is_one_line_in_the_cli(tmp_path, capsys):
    argv = ["bench", "dtnu", "--generate", "--benchmarks", "B1", "--sample", "1",
            "--out", str(tmp_path), "--executor", "dask", "--executor-option",
            "address=127.0.0.1:9", "--executor-option", "timeout=0.5"]
    assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "timeout" in lines[0] and "'127.0.0.1:9'" in lines[0]


@pytest.mark.parametrize("address", ["not a url", "tcp://sched", "sched:http",
                                     "tcp://sched:70000", "tcp://:8786"])
def test_a_malformed_address_is_refused_before_any_connection(tmp_path, capsys, address):
    argv = ["bench", "dtnu", "--generate", "--benchmarks", "B1", "--sample", "1",
            "--out", str(tmp_path), "--executor", "dask", "--executor-option",
            f"address={address}"]
    assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "--executor-option" in lines[0] and "address" in lines[0]
    assert repr(address) in lines[0]


@pytest.mark.parametrize("address", ["tcp://sched:8786", "sched:8786", "tls://10.0.0.1:8786",
                                     "tcp://[::1]:8786"])
def test_well_formed_addresses_are_accepted(address):
    assert DaskExecutorConfig(address=address).address == address


@pytest.mark.parametrize("timeout", [0, -1.0, float("inf")])
def test_a_timeout_that_is_not_a_positive_time_is_refused(timeout):
    with pytest.raises(ValueError, match="timeout"):
        DaskExecutorConfig(address="tcp://sched:8786", timeout=timeout)


def test_a_server_that_is_not_a_dask_scheduler_is_one_line(tmp_path):
    """An HTTP server's reply read as a Dask frame asks for exabytes (MemoryError); the
    half-made client's failing ``__del__`` must not add lines either."""
    import socket
    import subprocess
    import sys
    import threading

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)
    port = server.getsockname()[1]

    def answer() -> None:
        while True:
            try:
                connection, _ = server.accept()
            except OSError:
                return
            connection.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n" * 8)

    threading.Thread(target=answer, daemon=True).start()
    try:
        done = subprocess.run(
            [sys.executable, "-m", "maneuver.cli.main", "bench", "dtnu", "--generate",
             "--benchmarks", "B1", "--sample", "1", "--out", str(tmp_path), "--executor",
             "dask", "--executor-option", f"address=tcp://127.0.0.1:{port}",
             "--executor-option", "timeout=2"], capture_output=True, text=True, timeout=120)
    finally:
        server.close()
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "executor.address" in lines[0], done.stderr
