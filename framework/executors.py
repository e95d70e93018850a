"""Choosing the executor that runs a batch of independent jobs.

Batch work (benchmarks, data generation) never names an executor class: it asks
the registry for the one the user chose, by name, with options checked against
the executor's config dataclass like any stack table.  On the command line that is
``--executor NAME`` (default ``local``) and ``--executor-option KEY=VALUE``
(repeatable; the value is read as a TOML value, so ``workers=4`` is an integer and
``address=tcp://host:8786`` a string); ``--workers N`` stays as a shortcut for
``--executor-option workers=N``.

A worker count is capped at :data:`WORKERS_PER_CPU` times the CPUs this process may
run on (:func:`usable_cpus`), with one warning line on stderr: more processes
than that only share the same CPUs, and a typing slip (``workers=100000``) must not
fork a hundred thousand processes.

No thesis section: executors are infrastructure, not part of the methods.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import sys
import tomllib
from collections.abc import Callable, Iterable, Iterator, Mapping
from typing import Any

from maneuver.errors import ConfigError, ManeuverError
from maneuver.options import build_options
from maneuver.protocols import Executor
from maneuver.specs import resolve

DEFAULT_EXECUTOR = "local"
OPTION_FLAG = "--executor-option"
#: The ``args`` attribute where :func:`add_executor_arguments` keeps the caller's
#: default worker count (applied when neither ``--workers`` nor an option gives one).
_DEFAULT_WORKERS = "executor_default_workers"
#: A value starting with one of these is meant as TOML and must parse as TOML.
_TOML_OPENERS = ('"', "'", "[", "{")
#: Worker processes allowed per usable CPU (jobs that wait on I/O may use a few more
#: processes than CPUs; beyond this factor they only compete for the same CPUs).
WORKERS_PER_CPU = 4


class JobLostError(ManeuverError):
    """A job whose worker process died on every attempt (a crash, ``os._exit``, the
    out-of-memory killer): the batch stops, with every finished output kept."""


def usable_cpus() -> int:
    """CPUs this process may run on: its affinity mask where the OS has one (a
    container or ``taskset`` limits it below ``os.cpu_count()``), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # no affinity masks on this platform
        return os.cpu_count() or 1


def worker_count(requested: int, *, executor: str) -> int:
    """The worker processes an executor starts for ``requested`` (0: one per usable
    CPU), capped at ``WORKERS_PER_CPU`` per usable CPU with one line on stderr."""
    cpus = usable_cpus()
    if requested == 0:
        return cpus
    cap = WORKERS_PER_CPU * cpus
    if requested > cap:
        print(f"maneuver: warning: executor {executor!r}: workers={requested} is more "
              f"than this machine can run ({cpus} CPU(s), at most {WORKERS_PER_CPU} "
              f"workers each): using {cap}", file=sys.stderr)
        return cap
    return requested


@contextlib.contextmanager
def job_outputs(executor: Executor | None, fn: Callable[[Any], Any], jobs: Iterable[Any], *,
                label: str = "") -> Iterator[Iterator[tuple[int, Any]]]:
    """``(index, output)`` of every job as it finishes, on ``executor`` (in this process
    and in order when it is ``None``), inside a ``with`` block.

    Why a block: leaving it however it ends (exhausted, an error, Ctrl-C) closes the
    executor's generator, which cancels the jobs in flight and stops its workers
    now, not whenever the generator happens to be collected.
    """
    outputs: Iterator[tuple[int, Any]] = (
        enumerate(map(fn, jobs)) if executor is None
        else executor.imap_unordered(fn, jobs, label=label))
    try:
        yield outputs
    finally:
        close = getattr(outputs, "close", None)
        if close is not None:
            close()


def outputs_in_order(executor: Executor, fn: Callable[[Any], Any], jobs: Iterable[Any], *,
                     label: str = "") -> list[Any]:
    """``executor.imap_unordered`` put back in job order: every executor's ``map``."""
    job_list = list(jobs)
    outputs: list[Any] = [None] * len(job_list)
    for index, output in executor.imap_unordered(fn, job_list, label=label):
        outputs[index] = output
    return outputs


def build_executor(host: Any, name: str, options: Mapping[str, Any], *, source: str,
                   defaults: Mapping[str, Any] | None = None) -> Executor:
    """The executor ``name`` of the registry, configured by ``options``.

    ``options`` are checked against the executor's config dataclass (unknown key or
    wrong type: a :class:`~maneuver.errors.ConfigError` naming ``source`` and the
    key).  ``defaults`` are the caller's preferences (``progress=False`` where the
    caller shows its own progress): each applies only where the executor's config
    has that field and ``options`` do not set it, so any executor accepts them.
    """
    spec = host.registry.lookup("executor", name)
    config_class = resolve(spec.config)
    fields = {field.name for field in dataclasses.fields(config_class)} \
        if dataclasses.is_dataclass(config_class) else set()
    merged = {key: value for key, value in (defaults or {}).items()
              if key in fields and key not in options}
    merged.update(options)
    config = build_options(config_class, merged, source=source, table="executor")
    return spec.factory(config)


def parse_option(text: str, *, source: str = OPTION_FLAG) -> tuple[str, Any]:
    """``KEY=VALUE`` -> ``(key, value)``, the value read as a TOML value.

    A value that is not TOML is taken as a bare string (``address=tcp://h:8786``),
    unless it opens like TOML (a quote, ``[`` or ``{``): then it must parse.
    """
    key, sep, raw = text.partition("=")
    key, raw = key.strip(), raw.strip()
    if not sep or not key.isidentifier() or not raw:
        raise ConfigError("expected KEY=VALUE, e.g. workers=4", source=source, value=text)
    try:
        document = tomllib.loads(f"value = {raw}")
    except tomllib.TOMLDecodeError:
        if raw.startswith(_TOML_OPENERS) or "\n" in raw:
            raise ConfigError("the value is not a TOML value", source=source,
                              field=f"executor.{key}", value=raw) from None
        return key, raw
    if set(document) != {"value"}:
        raise ConfigError("the value is not one TOML value", source=source,
                          field=f"executor.{key}", value=raw)
    return key, document["value"]


def parse_options(texts: Iterable[str], *, source: str = OPTION_FLAG) -> dict[str, Any]:
    """Every ``KEY=VALUE`` of ``texts``; a key given twice is refused."""
    options: dict[str, Any] = {}
    for text in texts:
        key, value = parse_option(text, source=source)
        if key in options:
            raise ConfigError("option given twice", source=source, field=f"executor.{key}",
                              value=text)
        options[key] = value
    return options


def add_executor_arguments(parser: argparse.ArgumentParser, *,
                           default_workers: int | None = None) -> None:
    """``--executor``, ``--executor-option`` and the ``--workers`` shortcut.

    ``default_workers`` is the worker count used when neither ``--workers`` nor
    ``--executor-option workers=N`` is given (``None``: the executor's own default).
    """
    parser.add_argument("--executor", default=DEFAULT_EXECUTOR, metavar="NAME",
                        help="where the jobs run (see 'maneuver plugins'): "
                             f"default {DEFAULT_EXECUTOR!r}; 'dask' for a Dask cluster")
    parser.add_argument(OPTION_FLAG, dest="executor_option", action="append", default=[],
                        metavar="KEY=VALUE",
                        help="an option of the executor, value in TOML "
                             "(repeatable), e.g. workers=4 or address=tcp://host:8786")
    default = "the executor's default" if default_workers is None else default_workers
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help=f"parallel jobs (default {default}; 1 keeps timings "
                             f"comparable): short for {OPTION_FLAG} workers=N")
    parser.set_defaults(**{_DEFAULT_WORKERS: default_workers})


def executor_from_args(args: argparse.Namespace, host: Any = None, *,
                       defaults: Mapping[str, Any] | None = None) -> Executor:
    """The executor chosen by the options of :func:`add_executor_arguments`.

    ``host`` defaults to a fresh plugin host; ``defaults`` as in
    :func:`build_executor` (the ``--workers`` default joins them).
    """
    options = parse_options(getattr(args, "executor_option", None) or [])
    workers = getattr(args, "workers", None)
    if workers is not None:
        if "workers" in options and options["workers"] != workers:
            raise ConfigError(f"--workers {workers} and {OPTION_FLAG} "
                              f"workers={options['workers']!r} disagree; give one",
                              source=OPTION_FLAG, field="executor.workers")
        options["workers"] = workers
    preferred = dict(defaults or {})
    default_workers = getattr(args, _DEFAULT_WORKERS, None)
    if default_workers is not None:
        preferred.setdefault("workers", default_workers)
    if host is None:
        from maneuver.plugin_host import build_plugin_host

        host = build_plugin_host()
    name = getattr(args, "executor", None) or DEFAULT_EXECUTOR
    return build_executor(host, name, options, source=OPTION_FLAG, defaults=preferred)
