"""Native solvers never write to the process's stdout or stderr.

Why this module: ``maneuver solve --json`` promises that stdout holds exactly the
JSON document(s), and a library's banner in the middle of it makes the output
unreadable.  Native solvers print whatever their version prints: HiGHS 1.16 writes
its copyright banner (two lines, from C++) at the first log event of a ``Highs``
whose ``output_flag`` is still on, and that event can be as innocent as
unsubscribing a callback.  Silencing through options (``output_flag=False``,
cvxpy's ``verbose=False``) is done wherever an option exists; this module is the
second line, for everything an option does not reach: :func:`native_output_silenced`
points file descriptors 1 and 2 at ``/dev/null`` around a native call and puts them
back afterwards, flushing the C library's buffers on both sides so that nothing
written before leaks out late and nothing written inside lands on the real streams.

Thread safety: the descriptors belong to the process, not to a thread, so the
redirection is shared: the first caller to enter sets it up, the last one to leave
restores it (a counter under a lock); nested and concurrent calls are cheap.  While
any native call is in flight, bytes written to descriptors 1 and 2 by *any* thread
are discarded; Python's own ``sys.stdout`` is flushed on entry, and what it buffers
meanwhile is written after the descriptors are restored.  The solves of this
project run one at a time per process (executors use processes), so no other output
is in flight meanwhile.

Where descriptors cannot be duplicated (closed, or a platform without ``dup2``) the
call runs unsilenced rather than failing.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import os
import sys
import threading
from collections.abc import Iterator

__all__ = ["native_output_silenced"]

_STREAMS = (1, 2)
"""The descriptors silenced: stdout and stderr."""

_lock = threading.Lock()
_depth = 0
_saved: list[int] | None = None
"""Duplicates of the silenced descriptors while a redirection is active."""


@functools.cache
def _libc() -> ctypes.CDLL | None:
    """The process' C library, opened once (every silenced call flushes through it)."""
    try:
        return ctypes.CDLL(None)
    except OSError:
        return None


def _flush_c_streams() -> None:
    """``fflush(NULL)``: push out what the C library buffers for every stream (C++
    iostreams synchronised with stdio go through it too)."""
    libc = _libc()
    if libc is not None:
        with contextlib.suppress(OSError, AttributeError, TypeError):
            libc.fflush(None)


def _flush_python_streams() -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            if stream is not None:
                stream.flush()
        except (OSError, ValueError, AttributeError):
            pass


def _redirect() -> list[int] | None:
    """Point descriptors 1 and 2 at ``/dev/null``; their duplicates, or ``None``."""
    _flush_python_streams()
    _flush_c_streams()
    saved: list[int] = []
    try:
        for fd in _STREAMS:
            saved.append(os.dup(fd))
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            for fd in _STREAMS:
                os.dup2(devnull, fd)
        finally:
            os.close(devnull)
    except OSError:
        _restore(saved)
        return None
    return saved


def _restore(saved: list[int]) -> None:
    """Put back the descriptors saved by :func:`_redirect` and close the duplicates."""
    _flush_c_streams()
    for fd, duplicate in zip(_STREAMS, saved, strict=False):
        try:
            os.dup2(duplicate, fd)
        except OSError:
            pass
        finally:
            os.close(duplicate)


@contextlib.contextmanager
def native_output_silenced() -> Iterator[None]:
    """Discard what native code writes to stdout/stderr while the block runs.

    Re-entrant and shared between threads (see the module docstring); the
    descriptors are restored when the last caller leaves, whatever the outcome.
    """
    global _depth, _saved
    with _lock:
        if _depth == 0:
            _saved = _redirect()
        _depth += 1
    try:
        yield
    finally:
        with _lock:
            _depth -= 1
            if _depth == 0 and _saved is not None:
                _restore(_saved)
                _saved = None


def _after_fork_in_child() -> None:
    """A forked child inherits the descriptors as they are; a redirection in flight in
    the parent (another thread solving) is not the child's: undo it there."""
    global _lock, _depth, _saved
    _lock = threading.Lock()
    if _saved is not None:
        _restore(_saved)
    _depth = 0
    _saved = None


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)
