"""A dependency-free progress line for long work (data generation, training, benchmarks).

On a terminal it redraws one line; otherwise (CI, log files) it prints at most
about twenty lines per task so logs stay readable, and a task repeated many times (a
training epoch) may ask for its lines to be at least ``min_interval`` seconds apart:
a short epoch then logs only its last line, a long one a line every so often.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


def clock(seconds: float) -> str:
    """``MM:SS`` (``H:MM:SS`` from an hour): how every progress line writes a duration."""
    seconds = max(0, int(seconds))
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes:02d}:{secs:02d}"


class Progress:
    """Counts finished units of work and shows rate and time left."""

    def __init__(self, total: int | None, label: str = "", *, stream: TextIO | None = None,
                 enabled: bool = True, min_interval: float = 0.0) -> None:
        self.total = total
        self.min_interval = min_interval
        self.label = label
        self.done = 0
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.started = time.perf_counter()
        self._interactive = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_print = -1.0
        self._last_fraction = -1.0

    def advance(self, units: int = 1, note: str = "") -> None:
        """Record ``units`` more finished units."""
        self.done += units
        if self.enabled:
            self._show(note)

    def _line(self, note: str) -> str:
        elapsed = time.perf_counter() - self.started
        head = f"{self.label}: " if self.label else ""
        if self.total:
            left = elapsed / self.done * (self.total - self.done) if self.done else 0.0
            text = (f"{head}{self.done}/{self.total} [{clock(elapsed)} elapsed, "
                    f"~{clock(left)} left]")
        else:
            text = f"{head}{self.done} [{clock(elapsed)} elapsed]"
        return f"{text} {note}".rstrip()

    def _show(self, note: str) -> None:
        now = time.perf_counter()
        finished = self.total is not None and self.done >= self.total
        if self._interactive:
            if finished or now - self._last_print > 0.2:
                self.stream.write("\r" + self._line(note) + ("\n" if finished else ""))
                self.stream.flush()
                self._last_print = now
            return
        fraction = self.done / self.total if self.total else 0.0
        due = now - max(self._last_print, self.started) >= self.min_interval and (
            fraction - self._last_fraction >= 0.05
            or (not self.total and now - self._last_print > 10))
        if finished or due:
            self.stream.write(self._line(note) + "\n")
            self.stream.flush()
            self._last_fraction = fraction
            self._last_print = now

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def close(self) -> None:
        """Finish the line on a terminal (also when a ``with`` block ends)."""
        if self.enabled and self._interactive and not (
            self.total is not None and self.done >= self.total
        ):
            self.stream.write("\n")
            self.stream.flush()
