"""Running a batch of jobs into a CSV file, one row as each job finishes.

Benchmarks and data generation share this: rows already in the file (``previous``,
from a ``--resume``) are kept, every new row is flushed as soon as its job returns,
so an interrupted batch loses nothing it finished; progress is shown meanwhile.  On
interruption (``KeyboardInterrupt``, an error in ``describe``) the executor's
generator is closed at once, which cancels the jobs in flight and stops its workers.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from maneuver.progress import Progress
from maneuver.protocols import Executor


def read_rows(path: Path) -> list[dict[str, Any]]:
    """Rows of a CSV file written by :func:`run_into_csv` (none when it is absent)."""
    if not path.exists():
        return []
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def run_into_csv(executor: Executor, job: Callable[[Any], dict[str, Any]], jobs: Iterable[Any],
                 path: Path, fields: Sequence[str], *, previous: Sequence[dict[str, Any]] = (),
                 label: str = "", describe: Callable[[dict[str, Any]], str] = lambda row: ""
                 ) -> list[dict[str, Any]]:
    """Run ``job`` over ``jobs`` and write ``previous`` plus every new row to ``path``."""
    todo = list(jobs)
    rows = list(previous)
    progress = Progress(len(todo), label)
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(fields))
        writer.writeheader()
        writer.writerows(previous)
        handle.flush()
        outputs = executor.imap_unordered(job, todo)
        try:
            for _, row in outputs:
                writer.writerow(row)
                handle.flush()
                rows.append(row)
                progress.advance(note=describe(row))
        finally:
            # stop the executor's workers now, not when the generator is collected
            close = getattr(outputs, "close", None)
            if close is not None:
                close()
            progress.close()
    return rows
