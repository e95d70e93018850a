"""Shared fixtures of the ``maneuver bench dtnu`` tests: benchmark files of a small
thesis-format DTNU, the command's options, its CSV rows and fake stacks."""

from __future__ import annotations

import argparse
import csv
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

import maneuver.stack
from maneuver.problems.dtnu.experiments import bench, benchmark_data

#: The DTNU of thesis Figure 6.2, in the thesis' benchmark format.
DTNU_TEXT = (
    "Set of controllables = [0, 1, 2]\n"
    "Set of uncontrollables = [3]\n"
    "Set of free constraints = [[[1, 0, Decimal('1'), Decimal('6')]], "
    "[[2, 0, Decimal('7'), Decimal('10')]], "
    "[[3, 1, Decimal('0'), Decimal('2')], [3, 2, Decimal('0'), Decimal('10')]]]\n"
    "Set of contingency links = {0: [3, [[Decimal('5'), Decimal('20')]]]}\n"
)
#: The files of B1, B2 and B3.
BENCHMARK_FILES = ("10-20.txt", "20-25.txt", "25-30.txt")


def _benchmark_folder(path: Path, copies: int = 2,
                      files: tuple[str, ...] = BENCHMARK_FILES) -> Path:
    path.mkdir(parents=True)
    for name in files:
        (path / name).write_text("\n".join([DTNU_TEXT] * copies))
    return path


@pytest.fixture
def benchmark_folder() -> Callable[..., Path]:
    """``benchmark_folder(path, copies=2, files=B1-B3)``: ``path`` made, each of the
    benchmark ``files`` in it holding ``copies`` DTNUs."""
    return _benchmark_folder


@pytest.fixture
def thesis_benchmarks(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Callable[[int], Path]:
    """``thesis_benchmarks(copies)``: ``tmp_path/dtnu-thesis`` holding B1-B3 of
    ``copies`` DTNUs each, found through ``$MANEUVER_DTNU_BENCHMARKS`` alone."""
    def make(copies: int) -> Path:
        directory = _benchmark_folder(tmp_path / "dtnu-thesis", copies)
        monkeypatch.delenv(benchmark_data.DATA_VARIABLE, raising=False)
        monkeypatch.setenv(benchmark_data.ENVIRONMENT_VARIABLE, str(directory))
        return directory

    return make


@pytest.fixture
def fake_stacks(monkeypatch: pytest.MonkeyPatch) -> Callable[[Callable[[str], Any]], None]:
    """``fake_stacks(make)``: ``maneuver bench dtnu`` solves with ``make(name)`` for each
    stack it loads (its cache of stacks emptied)."""
    def install(make: Callable[[str], Any]) -> None:
        monkeypatch.setattr(bench, "_stack_cache", {})
        monkeypatch.setattr(maneuver.stack, "load_stack",
                            lambda name, host=None, budget=None: make(name))

    return install


def _parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    return parser.parse_args(list(argv))


@pytest.fixture
def parse() -> Callable[..., argparse.Namespace]:
    """``parse(*argv)``: the options of ``maneuver bench dtnu``."""
    return _parse


def _csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture
def csv_rows() -> Callable[[Path], list[dict[str, str]]]:
    """``csv_rows(path)``: the rows of a CSV file, as dictionaries."""
    return _csv_rows
