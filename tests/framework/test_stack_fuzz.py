"""Fuzzing stack files: random mutations of the shipped stack TOML files either
assemble into a stack or raise a :class:`~maneuver.errors.ManeuverError` with a
message, never another exception (``KeyError``, ``TypeError``, ``RecursionError``...).

Mutations are textual (characters flipped, inserted, deleted, lines duplicated) and
structural (a value of the parsed table replaced by one of another type or an
extreme number, a table or key renamed, a table nested), so both the TOML reader
and the checks of every component's options are exercised.
"""

from __future__ import annotations

import copy
import importlib.resources
import tempfile
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from maneuver.errors import ManeuverError
from maneuver.stack import Stack, load_stack
from maneuver.testing import plugin_host_for_tests

HOST = plugin_host_for_tests()
SOURCES = sorted(
    (f"{package}/{entry.name}", entry.read_text(encoding="utf-8"))
    for package in ("maneuver.problems.itinerary.stacks", "maneuver.problems.dtnu.stacks")
    for entry in importlib.resources.files(package).iterdir() if entry.name.endswith(".toml"))
assert len(SOURCES) >= 8
ALPHABET = st.sampled_from([*"[]{}=\"'.,#\n abcdefghilmnorstuz0123456789-+_", "\x00", "é"])
ODD_VALUES: list[Any] = [
    None, True, -1, 0, 10**30, -(10**30), 1e308, float("inf"), float("nan"), "", "x" * 300,
    "1e999999999", "itinerary", "dtnu", "highs", "zeta", [], [1, 2], {}, {"name": 3},
    {"name": "nope"}, [{"name": "zeta"}], "../../../etc/passwd",
]
KEYS = ["name", "problem", "solver", "bound", "heuristics", "backend", "model", "budget",
        "time_limit", "node_limit", "executor", "description", "dominance", "heuristic",
        "max_states", "validation_samples", "validation_grace", "order", "unknown_key"]


def _toml_value(value: Any) -> str:
    if value is None:
        return '""'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return {"inf": "inf", "nan": "nan"}.get(str(value), repr(value))
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return "{" + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + "}"


def _toml(table: dict[str, Any]) -> str:
    """A small TOML writer (inline tables for nested values), enough for stacks."""
    return "\n".join(f"{key} = {_toml_value(value)}" for key, value in table.items()) + "\n"


@st.composite
def mutated_stack(draw: st.DrawFn, mutate_text: Callable[..., str]) -> str:
    """The text of a shipped stack after a few random mutations."""
    _, text = draw(st.sampled_from(SOURCES))
    if draw(st.booleans()):
        table = tomllib.loads(text)
        for _ in range(draw(st.integers(1, 3))):
            target = table
            keys = list(target)
            key = draw(st.sampled_from(keys))
            if isinstance(target[key], dict) and target[key] and draw(st.booleans()):
                target = target[key]
                key = draw(st.sampled_from(list(target)))
            action = draw(st.sampled_from(["value", "value", "rename", "add", "delete"]))
            if action == "value":
                target[key] = copy.deepcopy(draw(st.sampled_from(ODD_VALUES)))
            elif action == "rename":
                target[draw(st.sampled_from(KEYS))] = target.pop(key)
            elif action == "add":
                value = draw(st.sampled_from(ODD_VALUES))
                target[draw(st.sampled_from(KEYS))] = copy.deepcopy(value)
            else:
                del target[key]
        return _toml(table)
    return mutate_text(draw, text, ALPHABET, insert=10, delete=25)


@pytest.mark.filterwarnings("error")
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_mutated_stack_files_assemble_or_raise_a_maneuver_error(mutate_text: Callable[..., str],
                                                                data: st.DataObject) -> None:
    text = data.draw(mutated_stack(mutate_text))
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzz.toml"
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
        try:
            stack = load_stack(path, HOST)
        except ManeuverError as error:
            assert str(error).strip() and "\n" not in str(error).strip()
        else:
            assert isinstance(stack, Stack)


def test_the_writer_round_trips_the_shipped_stacks() -> None:
    """The structural mutations start from the same tables the files hold."""
    with tempfile.TemporaryDirectory() as folder:
        for name, text in SOURCES:
            path = Path(folder) / Path(name).name
            path.write_text(_toml(tomllib.loads(text)), encoding="utf-8")
            assert tomllib.loads(path.read_text()) == tomllib.loads(text)
            assert isinstance(load_stack(path, HOST), Stack)
