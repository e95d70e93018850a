"""Running a batch of jobs into a CSV file, one row as each job finishes.

Benchmarks and data generation share this: rows already in the file (``previous``,
from a ``--resume``) are kept, every new row is flushed as soon as its job returns,
so an interrupted batch loses nothing it finished; progress is shown meanwhile.  On
interruption (``KeyboardInterrupt``, an error in ``describe``) the executor's
generator is closed at once, which cancels the jobs in flight and stops its workers.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from maneuver.budget import check_time_limit
from maneuver.errors import ConfigError, InputError
from maneuver.executors import add_executor_arguments, job_outputs
from maneuver.outputs import prepare_output_folder
from maneuver.progress import Progress
from maneuver.protocols import Executor


def read_rows(path: Path, fields: Sequence[str] | None = None, *,
              optional: Sequence[str] = (),
              key: Callable[[dict[str, Any]], Any] | None = None) -> list[dict[str, Any]]:
    """Rows of a CSV file written by :func:`run_into_csv` (none when it is absent).

    With ``fields`` (the columns :func:`run_into_csv` writes), a file of another
    header is refused (:class:`~maneuver.errors.InputError` naming the file and the
    missing or unexpected columns; columns in ``optional`` may be missing, as in a
    CSV of an older version).  A torn last row (the file does not end with a line
    break, or the row lacks fields: an interrupted write) is dropped, and said on
    one line of stderr.  ``key`` is applied to every row kept: a row whose key
    cannot be read (``ValueError``, ``TypeError``) is refused with its line.
    """
    if not path.exists():
        return []
    if path.is_dir():
        raise InputError("expected a CSV file, found a folder", source=str(path))
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            text = handle.read()
    except UnicodeDecodeError as error:
        raise InputError(f"not a UTF-8 CSV file (byte {error.start}: "
                         f"{error.object[error.start:error.start + 1]!r}); a file this "
                         "command wrote is UTF-8, so it was changed since: move it away "
                         "or name another --out", source=str(path)) from None
    except OSError as error:
        raise InputError(f"cannot read it: {error.strerror or error}",
                         source=str(path)) from None
    if not text:
        return []
    lines = text.splitlines(keepends=True)
    torn = not text.endswith(("\n", "\r"))
    if torn and len(lines) == 1:  # only part of the header: no row was written
        print(f"maneuver: warning: dropped the torn header of {path}", file=sys.stderr)
        return []
    reader = csv.DictReader(io.StringIO(text, newline=""))
    header = list(reader.fieldnames or [])
    if fields is not None:
        missing = [f for f in fields if f not in header and f not in optional]
        unexpected = [f for f in header if f not in fields]
        if missing or unexpected:
            parts = []
            if missing:
                parts.append(f"missing columns {', '.join(missing)}")
            if unexpected:
                parts.append(f"unexpected columns {', '.join(unexpected)}")
            raise InputError(f"not a CSV written by this command ({'; '.join(parts)}); move it "
                             "away or choose another --out", source=str(path))
    rows = list(reader)
    if rows and (torn or _incomplete(rows[-1], header)):
        rows.pop()
        print(f"maneuver: warning: dropped a torn last row of {path}", file=sys.stderr)
    for number, row in enumerate(rows, start=2):
        if _incomplete(row, header):
            raise InputError(f"row {number} has {_width(row)} fields, the header "
                             f"{len(header)}", source=str(path))
        if key is not None:
            try:
                key(row)
            except (ValueError, TypeError, KeyError) as error:
                raise InputError(f"row {number} cannot be read ({error})",
                                 source=str(path)) from None
    return rows if key is None else _first_of_each_key(rows, key, path)


def _first_of_each_key(rows: list[dict[str, Any]], key: Callable[[dict[str, Any]], Any],
                       path: Path) -> list[dict[str, Any]]:
    """``rows`` without the ones whose key an earlier row has (a CSV concatenated or
    edited by hand): resuming must measure each job once, so the first row is kept
    and the count dropped is said on one line of stderr."""
    seen: set[Any] = set()
    kept = []
    for row in rows:
        identity = key(row)
        if identity not in seen:
            seen.add(identity)
            kept.append(row)
    if len(kept) < len(rows):
        print(f"maneuver: warning: dropped {len(rows) - len(kept)} duplicated row(s) of "
              f"{path} (the same job as an earlier row; the first is kept)",
              file=sys.stderr)
    return kept


def _width(row: dict[Any, Any]) -> int:
    return sum(1 for k, v in row.items() if k is not None and v is not None) \
        + len(row.get(None) or ())


def _incomplete(row: dict[Any, Any], header: list[str]) -> bool:
    """A row with fewer or more fields than the header."""
    return None in row or any(row.get(name) is None for name in header)


def run_into_csv(executor: Executor, job: Callable[[Any], dict[str, Any]], jobs: Iterable[Any],
                 path: Path, fields: Sequence[str], *, previous: Sequence[dict[str, Any]] = (),
                 label: str = "", describe: Callable[[dict[str, Any]], str] = lambda row: ""
                 ) -> list[dict[str, Any]]:
    """Run ``job`` over ``jobs`` and write ``previous`` plus every new row to ``path``."""
    todo = list(jobs)
    rows = list(previous)
    with path.open("w", newline="") as handle, Progress(len(todo), label) as progress:
        writer = csv.DictWriter(handle, fieldnames=list(fields))
        writer.writeheader()
        writer.writerows(previous)
        handle.flush()
        with job_outputs(executor, job, todo) as outputs:
            for _, row in outputs:
                writer.writerow(row)
                handle.flush()
                rows.append(row)
                progress.advance(note=describe(row))
    return rows


def csv_cell(value: Any) -> Any:
    """A value as a CSV cell: empty for ``None`` and for non-finite floats (an
    unbounded or unknown figure), the value itself otherwise."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    return value


def check_positive(value: float | None, flag: str, *, integer: bool = False) -> None:
    """Refuse a ``flag`` value that is not a positive finite number (``None``: not given);
    seconds are judged by :func:`~maneuver.budget.check_time_limit`, as a Budget's are."""
    if value is None:
        return
    if not integer:
        check_time_limit(value, source=None, field=flag)
    elif not (value > 0 and math.isfinite(value)):
        raise ConfigError("expected a positive integer", field=flag, value=value)


def check_stacks(names: list[str], problem: str, host: Any = None) -> None:
    """Every name of ``--stacks`` resolves to a stack of ``problem`` (one line otherwise),
    before any work starts."""
    from maneuver.errors import ConfigError, UnknownComponentError
    from maneuver.stack import resolve_stack

    if host is None:
        from maneuver.plugin_host import build_plugin_host

        host = build_plugin_host()
    for name in names:
        try:
            config = resolve_stack(name, host)
        except UnknownComponentError as error:
            raise ConfigError(str(error), field="--stacks") from None
        if config.problem != problem:
            raise ConfigError(f"not a stack of problem {problem!r} (its problem is "
                              f"{config.problem!r})", field="--stacks", value=name)


def check_output_folder(path: Path | str, *, field: str) -> None:
    """Refuse a folder to be written that cannot be (a file is in the way, no
    permission), in one line naming ``field``, before any work starts; a folder that
    does not exist yet must be creatable, and is left for its writer to create
    (:func:`maneuver.outputs.prepare_output_folder` with ``keep=False``).
    """
    prepare_output_folder(path, field=field, keep=False)


def check_batch_arguments(args: Any) -> None:
    """The options every batch command shares: ``--workers`` and ``--out``.

    ``--workers`` must be at least 1; ``--out`` must be a folder or not exist yet (an
    existing file is refused), checked before any work starts.
    """
    workers = getattr(args, "workers", None)
    if workers is not None and workers < 1:
        raise ConfigError("expected at least 1 worker", field="--workers", value=workers)
    out = getattr(args, "out", None)
    if out is not None:
        check_output_folder(out, field="--out")


RESUME_HELP = "keep the rows already in the CSV and measure only the others"


def add_batch_arguments(parser: argparse.ArgumentParser, *, out: Path, out_help: str,
                        default_workers: int = 1) -> None:
    """The options a batch command ends with: where its jobs run (the executor's),
    the folder of its files (``--out``) and ``--resume``, which keeps the rows a
    previous run wrote (:func:`run_into_csv` with ``previous=``)."""
    add_executor_arguments(parser, default_workers=default_workers)
    parser.add_argument("--out", type=Path, default=out, help=out_help)
    parser.add_argument("--resume", action="store_true", help=RESUME_HELP)


def comma_names(text: object) -> list[str]:
    """The non-empty items of a comma-separated option (``"a, b,"`` -> ``["a", "b"]``)."""
    return [part.strip() for part in str(text).split(",") if part.strip()]


def integer_range(text: object, flag: str, *, low: int = 1,
                  example: str = "5-12") -> tuple[int, int]:
    """``"K"`` or ``"LOW-HIGH"`` as ``(first, last)``, both included, ``low <= first``;
    otherwise a :class:`ConfigError` naming ``flag``."""
    first, sep, last = str(text).partition("-")
    try:
        values = (int(first), int(last)) if sep else (int(first), int(first))
    except ValueError:
        raise ConfigError(f"expected K or LOW-HIGH, e.g. {example}", field=flag,
                          value=text) from None
    if values[0] < low or values[1] < values[0]:
        raise ConfigError(f"expected {low} <= LOW <= HIGH", field=flag, value=text)
    return values


def distinct_integers(text: object, flag: str, *, low: int = 1, high: int | None = None,
                      example: str) -> list[int]:
    """A comma-separated list of distinct integers in ``low..high`` (``high=None``:
    no upper end); otherwise a :class:`ConfigError` naming ``flag``."""
    try:
        values = [int(part) for part in comma_names(text)]
    except ValueError:
        values = []
    top = math.inf if high is None else high
    if not values or min(values) < low or max(values) > top or len(set(values)) != len(values):
        within = f"in {low}..{high}" if high is not None else f">= {low}"
        raise ConfigError(f"expected distinct integers {within}, comma-separated, "
                          f"e.g. {example}", field=flag, value=text)
    return values


def add_seeded_output_arguments(parser: argparse.ArgumentParser, *, made: str,
                                output_help: str) -> None:
    """``--seed`` and ``-o/--output`` of a generator: the same seed writes the same
    ``made`` (a graph, a file), so generated data can be made again from its options."""
    parser.add_argument("--seed", type=int, default=0,
                        help=f"random seed: the same seed gives the same {made}")
    parser.add_argument("-o", "--output", type=Path, required=True, help=output_help)
