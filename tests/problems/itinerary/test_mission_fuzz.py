"""Fuzzing the itinerary readers: random mutations of valid mission, graph and instance
files either load (and then solve to a :class:`~maneuver.result.Result`) or raise a
:class:`~maneuver.errors.ManeuverError` with a one-line message, never another
exception (``KeyError``, ``OverflowError``, ``RecursionError``...).

Textual mutations (characters, numbers swapped for extreme ones, duplicated slices:
duplicate keys) exercise the JSON, GraphML and edge-list parsers; structural ones
(a value of the parsed mission replaced by one of another type) exercise the field
checks behind them.
"""

from __future__ import annotations

import copy
import json
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from maneuver.budget import Budget
from maneuver.errors import ManeuverError
from maneuver.problems.itinerary.cli import example_mission_path, load_instance
from maneuver.problems.itinerary.formats.io import read_mission, write_graph
from maneuver.result import Result
from maneuver.stack import load_stack
from maneuver.testing import plugin_host_for_tests

GRAPH = {"directed": False, "multigraph": False, "graph": {},
         "nodes": [{"id": n} for n in "abcdef"],
         "links": [{"source": "a", "target": "b", "weight": 1},
                   {"source": "b", "target": "c", "weight": 2.5},
                   {"source": "c", "target": "d", "weight": 1},
                   {"source": "d", "target": "e", "weight": 4},
                   {"source": "e", "target": "f", "weight": 3},
                   {"source": "a", "target": "f", "weight": 10}]}
INSTANCE = {"start": "a", "dest": "f", "mandatory": ["c", "e"]}
SMALL_MISSION = {**INSTANCE, "graph": GRAPH}

with tempfile.TemporaryDirectory() as _folder:
    _graph = read_mission(example_mission_path()).graph
    _texts = {}
    for _suffix in (".graphml", ".edgelist"):
        write_graph(_graph, Path(_folder) / f"g{_suffix}")
        _texts[_suffix] = (Path(_folder) / f"g{_suffix}").read_text(encoding="utf-8")
CRISIS = example_mission_path().read_text(encoding="utf-8")
CRISIS_INSTANCE = json.dumps({key: value for key, value in json.loads(CRISIS).items()
                              if key != "graph"})
#: ``(files, texts)``: a mission file, or a graph file and an instance file.
SOURCES = [
    (("mission.json",), (CRISIS,)),
    (("mission.json",), (json.dumps(SMALL_MISSION, indent=1),)),
    (("graph.json", "instance.json"), (json.dumps(GRAPH, indent=1), json.dumps(INSTANCE))),
    (("graph.graphml", "instance.json"), (_texts[".graphml"], CRISIS_INSTANCE)),
    (("graph.edgelist", "instance.json"), (_texts[".edgelist"], CRISIS_INSTANCE)),
]
EXTREMES = ["1e999999999", "-1e999999999", "1e400", "-1", "-0", "0", "1e308", "1e-320",
            "NaN", "Infinity", "-Infinity", '"inf"', '"1e400"', "1" + "0" * 400, "true",
            "null", "[]", "{}", '""', "[" * 5000 + "]" * 5000, "0.1", "1_0", "2", '"a"',
            "99999999999999999999", "-99999999999999999999"]
ODD_VALUES: list[Any] = [None, True, -1, 0, 1.5, 10**30, 1e308, "", "zz", "a", [], ["a"],
                         ["a", "a"], ["zz"], [["a"]], {}, {"id": "a"}, "x" * 300]
ALPHABET = st.sampled_from([*"0123456789-+.eE[]{}(),:\"' \n<>/=#abcdefinstrgw", "\x00"])
HOST = plugin_host_for_tests()
STACK = load_stack("itinerary/dp", HOST, budget=Budget(time_limit=2))


def _paths_in(value: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    found = [prefix] if prefix else []
    if isinstance(value, dict):
        for key, item in value.items():
            found += _paths_in(item, (*prefix, key))
    elif isinstance(value, list):
        for index, item in enumerate(value):
            found += _paths_in(item, (*prefix, index))
    return found


def _structural(draw: st.DrawFn, text: str) -> str:
    data = json.loads(text)
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths_in(data)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = data
        for step in path[:-1]:
            parent = parent[step]
        action = draw(st.sampled_from(["value", "value", "delete", "add"]))
        if action == "value":
            parent[path[-1]] = copy.deepcopy(draw(st.sampled_from(ODD_VALUES)))
        elif action == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            key = draw(st.sampled_from(["weight", "id", "source", "mandatory", "extra"]))
            parent[key] = copy.deepcopy(draw(st.sampled_from(ODD_VALUES)))
        else:
            parent.append(copy.deepcopy(draw(st.sampled_from(ODD_VALUES))))
    return json.dumps(data)


@st.composite
def mutated(draw: st.DrawFn,
            mutate_text: Callable[..., str]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """A source, with one of its files mutated textually or structurally."""
    names, texts = draw(st.sampled_from(SOURCES))
    texts = list(texts)
    which = draw(st.integers(0, len(texts) - 1))
    if names[which].endswith(".json") and draw(st.booleans()):
        texts[which] = _structural(draw, texts[which])
    else:
        texts[which] = mutate_text(draw, texts[which], ALPHABET, delete=30,
                                   extremes=EXTREMES)
    return names, tuple(texts)


@pytest.mark.filterwarnings("error")
@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_mutated_missions_load_and_solve_or_raise_a_maneuver_error(
        mutate_text: Callable[..., str], data: st.DataObject) -> None:
    names, texts = data.draw(mutated(mutate_text))
    with tempfile.TemporaryDirectory() as folder:
        paths = []
        for name, text in zip(names, texts, strict=True):
            path = Path(folder) / name
            path.write_text(text, encoding="utf-8", errors="surrogatepass")
            paths.append(path)
        try:
            mission = load_instance(*paths)
        except ManeuverError as error:
            assert str(error).strip() and "\n" not in str(error).strip()
            return
        result = STACK.solve(mission)
        assert isinstance(result, Result)
        assert result.status.value in ("optimal", "feasible", "infeasible", "unknown")


def test_the_sources_load_and_solve() -> None:
    """The fuzz test starts from valid files."""
    with tempfile.TemporaryDirectory() as folder:
        for names, texts in SOURCES:
            paths = []
            for name, text in zip(names, texts, strict=True):
                (Path(folder) / name).write_text(text, encoding="utf-8")
                paths.append(Path(folder) / name)
            assert STACK.solve(load_instance(*paths)).status.value == "optimal"
