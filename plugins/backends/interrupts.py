"""Ctrl-C during a solve that runs in C code (HiGHS, directly or through cvxpy).

Why this module: Python runs its SIGINT handler (the one that raises
``KeyboardInterrupt``) only in the main thread and only between bytecodes, so while
``Highs.run()`` holds the main thread in C++ a Ctrl-C waits for the solve to end,
up to its whole time limit.  :func:`run_interruptibly` hands such a call to the
*solver thread* and keeps the main thread waiting on it, where the handler runs at
once.  On ``KeyboardInterrupt`` (or any other exception a signal handler raises
there) it raises the stop flag of a :class:`SolveInterrupt`, which HiGHS polls
through its simplex, IPM and MIP interrupt callbacks (it returns within
milliseconds, status ``Interrupted``, the model intact), and re-raises the
exception once the solver returned: the CLI turns it into ``maneuver: interrupted``
and exit code 130, and nothing half done is printed.

Some phases of HiGHS poll nothing for seconds on large models (MIP presolve, the
feasibility-jump heuristic, PDLP; they ignore the time limit too).  After
:data:`CANCEL_GRACE_SECONDS` the exception is raised anyway: the solve is
*abandoned*, its callbacks detached (a solver that calls into Python while the
interpreter shuts down aborts the process) and the solver thread retired; the
model concerned refuses further solves.

:func:`capturing_highs` is for libraries that create their own ``Highs`` (cvxpy):
while it is active, every ``highspy.Highs`` created on the current thread is
attached to a given :class:`SolveInterrupt`.

Outside the main thread (a thread-pool executor, a Dask worker) or where SIGINT is
not handled by Python (ignored, default action), no signal can reach the caller
while it waits, so the work runs directly, with no thread and no callback.
"""

from __future__ import annotations

import contextlib
import os
import queue
import signal
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

__all__ = ["CANCEL_GRACE_SECONDS", "SolveInterrupt", "capturing_highs", "interruptible_here",
           "run_interruptibly"]

T = TypeVar("T")

WAIT_SLICE_SECONDS = 0.05
"""How long the main thread blocks at a time while it waits (a real signal wakes it
at once; ``_thread.interrupt_main`` is seen at the end of the slice)."""

CANCEL_GRACE_SECONDS = 0.8
"""How long a stopped solver may take to return before it is abandoned (HiGHS
answers in milliseconds wherever it polls; this bounds Ctrl-C to about a second)."""

_INTERRUPT_CALLBACKS = ("cbSimplexInterrupt", "cbIpmInterrupt", "cbMipInterrupt")
"""The ``highspy.Highs`` callbacks at which HiGHS accepts ``user_interrupt``."""


class SolveInterrupt:
    """The stop flag of one solve, polled by the ``Highs`` objects attached to it."""

    def __init__(self) -> None:
        self._requested = threading.Event()
        self._lock = threading.Lock()
        self._attached: list[Any] = []
        self._closed = False

    @property
    def requested(self) -> bool:
        """Whether :meth:`cancel` was called."""
        return self._requested.is_set()

    def cancel(self) -> None:
        """Ask every attached solver to stop (thread-safe, idempotent)."""
        self._requested.set()

    def attach(self, highs: Any) -> None:
        """Subscribe to the interrupt callbacks of ``highs`` (a ``highspy.Highs``);
        a no-op once :meth:`close` was called."""
        with self._lock:
            if self._closed:
                return
            for name in _INTERRUPT_CALLBACKS:
                getattr(highs, name).subscribe(self._poll)
            self._attached.append(highs)

    def detach(self) -> None:
        """Unsubscribe from every attached solver (they call back no more)."""
        with self._lock:
            while self._attached:
                highs = self._attached.pop()
                for name in _INTERRUPT_CALLBACKS:
                    getattr(highs, name).unsubscribe(self._poll)

    def close(self) -> None:
        """:meth:`detach`, and refuse later attachments (an abandoned solve)."""
        with self._lock:
            self._closed = True
        self.detach()

    def _poll(self, event: Any) -> None:
        """HiGHS' callback, on the solver's thread: interrupt once cancelled.

        The flag is written at every poll, ``False`` too: HiGHS keeps the callback's
        input between runs, so an interrupt left set would stop the next solve of
        the same ``Highs`` at its first poll.
        """
        event.interrupt(self._requested.is_set())


def interruptible_here() -> bool:
    """Whether a signal can interrupt the caller: main thread, SIGINT handled by Python."""
    if threading.current_thread() is not threading.main_thread():
        return False
    return callable(signal.getsignal(signal.SIGINT))


class _Job:
    """One call handed to the solver thread, with its outcome."""

    def __init__(self, work: Callable[[], Any]) -> None:
        self.work = work
        self.done = threading.Event()
        self.value: Any = None
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            self.value = self.work()
        except BaseException as error:  # handed over to the waiting main thread
            self.error = error
        finally:
            self.done.set()


class _SolverThread:
    """A long-lived daemon thread that runs the main thread's solves one at a time.

    Why one thread kept for the process rather than one per solve: HiGHS keeps its
    task scheduler (the worker threads of parallel branch and bound) per calling
    thread, created at its first solve.  A thread that ends with it alive races
    HiGHS' teardown of the scheduler (``terminate called without an active
    exception``, SIGABRT); a thread kept alive reuses its scheduler for every solve
    and costs one hand-over (tens of microseconds) per solve.  A thread given up on
    (:meth:`retire`) shuts its scheduler down itself before it ends.
    """

    def __init__(self) -> None:
        self._jobs: queue.SimpleQueue[_Job | None] = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._loop, name="maneuver-solver", daemon=True)
        self._thread.start()

    def submit(self, work: Callable[[], Any]) -> _Job:
        """Queue ``work``; its :class:`_Job` says when it is done and how."""
        job = _Job(work)
        self._jobs.put(job)
        return job

    def retire(self) -> None:
        """End the thread once its current job returns."""
        self._jobs.put(None)

    def _loop(self) -> None:
        while (job := self._jobs.get()) is not None:
            job.run()
        _shut_down_highs_scheduler()


def _shut_down_highs_scheduler() -> None:
    """Stop the HiGHS scheduler of the current thread (detaching its workers)."""
    try:
        import highspy
    except ImportError:
        return
    reset = getattr(highspy.Highs, "resetThreadScheduler", None) or getattr(
        highspy.Highs, "resetGlobalScheduler", None)
    if reset is not None:
        reset(False)


_solver_lock = threading.Lock()
_solver_thread: _SolverThread | None = None


def _solver() -> _SolverThread:
    """The solver thread, started at the first interruptible solve."""
    global _solver_thread
    with _solver_lock:
        if _solver_thread is None:
            _solver_thread = _SolverThread()
        return _solver_thread


def _give_up(solver: _SolverThread) -> None:
    """Retire ``solver`` (busy with an abandoned job); the next solve starts another."""
    global _solver_thread
    with _solver_lock:
        if _solver_thread is solver:
            _solver_thread = None
    solver.retire()


def run_interruptibly(work: Callable[[], T], interrupt: SolveInterrupt) -> T:
    """``work()``, with the main thread free to take signals while it runs.

    In the main thread, ``work`` runs on the solver thread; an exception raised in
    the main thread meanwhile (``KeyboardInterrupt`` from Ctrl-C) cancels
    ``interrupt``, waits up to :data:`CANCEL_GRACE_SECONDS` for ``work`` to return
    (a further Ctrl-C in that time is absorbed), closes ``interrupt`` and retires the
    solver thread if it did not (the solve is abandoned) and is re-raised.
    ``work``'s own result or exception is passed through otherwise.  Elsewhere
    ``work()`` is simply called.
    """
    if not interruptible_here():
        return work()
    solver = _solver()
    job = solver.submit(work)
    try:
        while not job.done.wait(WAIT_SLICE_SECONDS):
            pass
    except BaseException:
        if not _stop(job, interrupt):
            interrupt.close()
            _give_up(solver)
        raise
    if job.error is not None:
        raise job.error
    return job.value


def _stop(job: _Job, interrupt: SolveInterrupt) -> bool:
    """Cancel ``interrupt`` and wait for ``job``, at most :data:`CANCEL_GRACE_SECONDS`;
    whether it ended.  A further Ctrl-C meanwhile is absorbed: the stop is on its way."""
    give_up_at = time.monotonic() + CANCEL_GRACE_SECONDS
    while True:
        try:
            interrupt.cancel()
            while not job.done.is_set():
                left = give_up_at - time.monotonic()
                if left <= 0:
                    break
                job.done.wait(min(left, WAIT_SLICE_SECONDS))
            return job.done.is_set()
        except KeyboardInterrupt:
            continue


_capture = threading.local()
_capture_lock = threading.Lock()
_capture_users = 0
_original_init: Any = None
"""``highspy.Highs.__init__`` while a capture is active; ``None`` otherwise."""
_init_was_own = True
"""Whether ``highspy.Highs`` defined ``__init__`` itself (else it is inherited)."""


def _capturing_init(original: Callable[..., None]) -> Callable[..., None]:
    """``highspy.Highs.__init__``, then the attachment of the new instance to the
    :class:`SolveInterrupt` of its thread when that thread is capturing."""

    def __init__(self: Any, *args: Any, **kwargs: Any) -> None:
        original(self, *args, **kwargs)
        interrupt = getattr(_capture, "interrupt", None)
        if interrupt is not None:
            # logging off first: HiGHS 1.16 prints its banner when a callback of a
            # logging instance is unsubscribed (the detach at the end of the capture).
            self.setOptionValue("output_flag", False)
            interrupt.attach(self)

    __init__.__wrapped__ = original  # type: ignore[attr-defined]
    return __init__


@contextlib.contextmanager
def capturing_highs(interrupt: SolveInterrupt) -> Iterator[None]:
    """Attach every ``highspy.Highs`` created on this thread meanwhile to ``interrupt``.

    For libraries that create and run their own ``Highs`` (cvxpy's HIGHS interface
    calls ``highspy.Highs()`` then ``run()``): while at least one capture is active
    in the process, ``highspy.Highs.__init__`` is wrapped so that the instances
    created on a capturing thread are attached (the class itself, and every
    instance created elsewhere, are unchanged).  The original ``__init__`` is put
    back when the last capture ends; the instances are detached.
    """
    import highspy

    global _capture_users, _original_init, _init_was_own
    with _capture_lock:
        if _capture_users == 0:
            _init_was_own = "__init__" in vars(highspy.Highs)
            _original_init = highspy.Highs.__init__
            highspy.Highs.__init__ = _capturing_init(_original_init)
        _capture_users += 1
    _capture.interrupt = interrupt
    try:
        yield
    finally:
        _capture.interrupt = None
        interrupt.detach()
        with _capture_lock:
            _capture_users -= 1
            if _capture_users == 0:
                _restore_init(highspy.Highs)


def _restore_init(highs_class: Any) -> None:
    """Put ``highspy.Highs.__init__`` back as it was before the first capture."""
    global _original_init
    if _init_was_own:
        highs_class.__init__ = _original_init
    else:
        del highs_class.__init__
    _original_init = None


def _after_fork_in_child() -> None:
    """A forked child (``ProcessPoolExecutor`` workers) has none of the parent's
    threads: forget the solver thread, renew the locks, undo a capture in flight."""
    global _solver_lock, _solver_thread, _capture_lock, _capture_users
    _solver_lock = threading.Lock()
    _solver_thread = None
    _capture_lock = threading.Lock()
    _capture.interrupt = None
    if _capture_users:
        import highspy

        _restore_init(highspy.Highs)
        _capture_users = 0


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)
