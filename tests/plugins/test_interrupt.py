"""Ctrl-C stops a MILP solve (HiGHS directly or through cvxpy), in-process and in the CLI.

The in-process tests send a real SIGINT to the main thread while HiGHS runs (the
solver's own interrupt callback says when it has started) and check that HiGHS
itself was stopped: status ``Interrupted``, not a solve run to its end.  The CLI
tests interrupt ``maneuver solve`` on a flow model that HiGHS cannot finish in a
minute; the bound on the time to exit is a functional check (before the fix it
took the whole time limit), not a timing measurement.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.sparse as sp

from maneuver.budget import Budget
from maneuver.plugins.backends import interrupts
from maneuver.plugins.backends.highs import HighsModel
from maneuver.plugins.backends.interrupts import (
    SolveInterrupt,
    capturing_highs,
    interruptible_here,
    run_interruptibly,
)
from maneuver.plugins.backends.milp import MilpModel, MilpStatus
from maneuver.testing import needs_extra

pytestmark = pytest.mark.skipif(not hasattr(signal, "pthread_kill"),
                                reason="needs POSIX signals (signal.pthread_kill)")

@pytest.fixture(autouse=True)
def python_handles_sigint():
    """Every test here starts with Python's own SIGINT handler (another test or a
    library, a Dask cluster for one, may leave SIGINT ignored: then no signal can
    reach a solve, and the work rightly runs without a solver thread)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


EXIT_BOUND_SECONDS = 10.0
"""Functional bound on SIGINT -> exit (HiGHS stops in milliseconds; unfixed, the
process waited for the solve's whole time limit)."""


def _market_split(model: MilpModel, m: int = 4, n: int = 30, seed: int = 0) -> MilpModel:
    """A market-split MIP (Cornuéjols and Dawande): tiny, yet far beyond a minute of
    branch and bound; the deviations from the targets are minimised."""
    rng = np.random.default_rng(seed)
    weights = rng.integers(0, 100, (m, n)).astype(float)
    targets = np.floor(weights.sum(axis=1) / 2)
    model.add_variables(n, upper=1.0, integer=True)
    model.add_variables(2 * m, cost=1.0)
    for i in range(m):
        model.add_rows([targets[i]], [targets[i]], [0],
                       np.concatenate([np.arange(n), [n + i, n + m + i]]),
                       np.concatenate([weights[i], [1.0, -1.0]]))
    return model


def _covering_lp(model: MilpModel, size: int = 5000, density: float = 0.01) -> MilpModel:
    """A random covering LP that takes simplex and IPM seconds."""
    rng = np.random.default_rng(1)
    matrix = sp.random(size, size, density=density, format="csr", random_state=1,
                       data_rvs=lambda k: rng.integers(1, 100, k))
    model.add_variables(size, cost=rng.integers(1, 100, size).astype(float))
    model.add_rows(rng.integers(100, 1000, size).astype(float), np.inf, matrix.indptr[:-1],
                   matrix.indices, matrix.data.astype(float))
    return model


def _sigint_main_when(started: threading.Event) -> threading.Thread:
    """A thread that sends SIGINT to the main thread once ``started`` is set."""
    main = threading.main_thread().ident
    assert main is not None

    def fire() -> None:
        if started.wait(120):
            signal.pthread_kill(main, signal.SIGINT)

    thread = threading.Thread(target=fire, daemon=True)
    thread.start()
    return thread


def _sigint_main_after(seconds: float) -> threading.Thread:
    started = threading.Event()
    timer = threading.Timer(seconds, started.set)
    timer.daemon = True
    timer.start()
    return _sigint_main_when(started)


CASES = {
    "simplex": (lambda: _covering_lp(HighsModel()), True, "cbSimplexInterrupt"),
    "ipm": (lambda: _covering_lp(HighsModel(options={"solver": "ipm"})), True,
            "cbIpmInterrupt"),
    "branch_and_bound": (lambda: _market_split(HighsModel()), False, "cbMipInterrupt"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_sigint_stops_highs_and_leaves_the_model_usable(case: str) -> None:
    import highspy

    build, relax, callback = CASES[case]
    model = build()
    started = threading.Event()
    getattr(model._highs, callback).subscribe(lambda event: started.set())
    firing = _sigint_main_when(started)
    with pytest.raises(KeyboardInterrupt):
        model.solve(Budget(60).start(), relax=relax)
    firing.join(5)
    assert started.is_set()
    assert model._highs.getModelStatus() == highspy.HighsModelStatus.kInterrupt
    again = model.solve(Budget(0.5).start(), relax=relax)  # no stale stop request
    assert again.stats["highs_status"] != "Interrupted by user"
    assert again.status in (MilpStatus.TIME_LIMIT, MilpStatus.OPTIMAL)


def test_sigint_stops_a_cvxpy_solve() -> None:
    needs_extra("cvxpy", "cvxpy")
    from maneuver.plugins.backends.cvxpy_backend import CvxpyModel

    model = _market_split(CvxpyModel())
    firing = _sigint_main_after(1.0)
    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        model.solve(Budget(60).start())
    elapsed = time.monotonic() - started
    firing.join(5)
    # the Highs that cvxpy created was stopped, not waited for until its 60 s limit
    assert elapsed < 1.0 + EXIT_BOUND_SECONDS
    assert model.solve(Budget(0.5).start()).status is MilpStatus.TIME_LIMIT


def test_highs_ignoring_the_stop_is_abandoned(monkeypatch: pytest.MonkeyPatch) -> None:
    model = _market_split(HighsModel())
    monkeypatch.setattr(SolveInterrupt, "cancel", lambda self: None)  # HiGHS never told
    firing = _sigint_main_after(0.3)
    with pytest.raises(KeyboardInterrupt):
        model.solve(Budget(3).start())
    firing.join(5)
    with pytest.raises(RuntimeError, match="build a new model"):
        model.solve(Budget(1).start())


def test_work_runs_on_the_solver_thread_from_the_main_thread_only() -> None:
    interrupt = SolveInterrupt()
    here = threading.current_thread()
    assert interruptible_here()
    ran_on = run_interruptibly(threading.current_thread, interrupt)
    assert ran_on is not here and ran_on.daemon
    assert run_interruptibly(threading.current_thread, interrupt) is ran_on  # kept
    seen: list[threading.Thread] = []
    other = threading.Thread(
        target=lambda: seen.append(run_interruptibly(threading.current_thread, interrupt)))
    other.start()
    other.join()
    assert seen == [other]  # no signal reaches another thread: called directly


def test_errors_of_the_work_pass_through() -> None:
    def fail() -> None:
        raise ValueError("from the solver thread")

    with pytest.raises(ValueError, match="from the solver thread"):
        run_interruptibly(fail, SolveInterrupt())


def test_a_stop_ignored_past_the_grace_is_abandoned() -> None:
    release = threading.Event()
    finished = threading.Event()
    threads: list[threading.Thread] = []

    def stubborn() -> None:  # ignores the stop request, like a phase that polls nothing
        threads.append(threading.current_thread())
        release.wait(60)
        finished.set()

    interrupt = SolveInterrupt()
    firing = _sigint_main_after(0.2)
    try:
        with pytest.raises(KeyboardInterrupt):
            run_interruptibly(stubborn, interrupt)
        firing.join(5)
        assert interrupt.requested and not finished.is_set()
        assert run_interruptibly(threading.current_thread, SolveInterrupt()) is not threads[0]
    finally:
        release.set()


def test_a_second_ctrl_c_while_stopping_is_absorbed(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(interrupts, "CANCEL_GRACE_SECONDS", 30.0)
    interrupt = SolveInterrupt()
    stopped = threading.Event()
    main = threading.main_thread().ident
    assert main is not None

    def slow_to_stop() -> None:
        waited = time.monotonic()
        while not interrupt.requested:  # bounded: a regression fails, never hangs
            if time.monotonic() - waited > 20:
                stopped.set()
                return
            time.sleep(0.01)
        time.sleep(0.1)
        signal.pthread_kill(main, signal.SIGINT)  # pressed again while stopping
        time.sleep(0.3)
        stopped.set()

    firing = _sigint_main_after(0.2)
    with pytest.raises(KeyboardInterrupt):
        run_interruptibly(slow_to_stop, interrupt)
    firing.join(5)
    assert stopped.is_set()  # the second one did not cut the wait short


def test_capture_attaches_only_highs_created_on_the_capturing_thread() -> None:
    import highspy

    before = vars(highspy.Highs)["__init__"]
    interrupt = SolveInterrupt()
    elsewhere: list[Any] = []
    with capturing_highs(interrupt):
        mine = highspy.Highs()
        other = threading.Thread(target=lambda: elsewhere.append(highspy.Highs()))
        other.start()
        other.join()
        assert interrupt._attached == [mine]
        assert type(mine) is highspy.Highs
    assert interrupt._attached == []
    assert vars(highspy.Highs)["__init__"] is before
    assert len(elsewhere) == 1


def _solve_in_child(queue: Any) -> None:
    model = _market_split(HighsModel(), n=6)
    queue.put(model.solve(Budget(10).start()).status.value)


@pytest.mark.skipif(sys.platform != "linux", reason="fork start method")
def test_a_forked_child_solves_after_the_parent_did() -> None:
    _market_split(HighsModel(), n=6).solve(Budget(10).start())  # starts the solver thread
    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    child = context.Process(target=_solve_in_child, args=(queue,))
    child.start()
    child.join(60)
    if child.is_alive():
        child.kill()
        pytest.fail("the forked child hung in its solve (the parent's solver thread)")
    assert child.exitcode == 0
    assert queue.get(timeout=5) in ("optimal", "infeasible")


# -- the CLI ------------------------------------------------------------------------


def _maneuver(*args: str, **kwargs: Any) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "maneuver.cli.main", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "MANEUVER_DISABLE_PLUGIN_AUTOLOAD": "1"},
                            **kwargs)


def _finished(process: subprocess.Popen[str], timeout: float) -> tuple[str, str]:
    try:
        return process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        process.communicate()
        pytest.fail(f"still running {timeout:.0f} s after SIGINT")


@pytest.fixture(scope="module")
def long_mission(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A mission whose flow model HiGHS does not solve within a minute."""
    folder = tmp_path_factory.mktemp("interrupt")
    for args in (("graph", "--kind", "terrain", "--nodes", "400", "--seed", "1",
                  "-o", str(folder / "graph.json")),
                 ("instances", "--graph", str(folder / "graph.json"), "--method", "uniform",
                  "--count", "1", "--mandatory", "30", "--missions", "--workers", "1",
                  "-o", str(folder / "missions"))):
        process = _maneuver("generate", "itinerary", *args)
        _, err = process.communicate(timeout=300)
        assert process.returncode == 0, err
    (mission,) = sorted((folder / "missions").glob("*.json"))
    return mission


def _interrupt_cli_solve(mission: Path, stack: str, after: Callable[[], None]) -> None:
    process = _maneuver("solve", str(mission), "--stack", stack, "--time-limit", "120")
    after()  # the model is built and HiGHS is solving by then
    process.send_signal(signal.SIGINT)
    out, err = _finished(process, EXIT_BOUND_SECONDS)
    assert process.returncode == 130, err
    assert err.splitlines() == ["maneuver: interrupted"]
    assert out == ""


def test_ctrl_c_stops_maneuver_solve_on_the_flow_model(long_mission: Path) -> None:
    _interrupt_cli_solve(long_mission, "itinerary/flow", lambda: time.sleep(4.0))


def test_ctrl_c_stops_maneuver_solve_on_the_cvxpy_flow_model(long_mission: Path) -> None:
    needs_extra("cvxpy", "cvxpy")
    _interrupt_cli_solve(long_mission, "itinerary/flow-cvxpy", lambda: time.sleep(5.0))
