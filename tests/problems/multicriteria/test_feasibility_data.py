"""The feasibility data set (thesis §5.2.1): seeded batches, resumable, plain text."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

from maneuver.errors import InputError
from maneuver.executors import build_executor
from maneuver.problems.multicriteria.learning.dataset import (
    COLUMNS,
    FEATURES,
    generate_dataset,
    load_dataset,
)
from maneuver.problems.multicriteria.simulator import crossing_probability
from maneuver.problems.multicriteria.terrain import generate_terrain
from maneuver.problems.multicriteria.weather import Weather

BATCHES, MISSIONS = 6, 4


@pytest.fixture(scope="module")
def terrain():
    return generate_terrain(30, 0)


def _make(terrain, folder, **kw):
    options = {"batches": BATCHES, "missions_per_batch": MISSIONS, "seed": 1,
               "progress": False, **kw}
    return generate_dataset(terrain, folder, **options)


class InterruptedExecutor:
    """Runs the jobs last first, in this process, and is interrupted (Ctrl-C) after
    ``finish`` of them: the order and the interruption of a real batch."""

    def __init__(self, finish: int) -> None:
        self.finish = finish

    def imap_unordered(self, fn: Callable[[Any], Any], jobs: Any, *,
                       label: str = "") -> Iterator[tuple[int, Any]]:
        job_list = list(jobs)
        for done, index in enumerate(reversed(range(len(job_list)))):
            if done == self.finish:
                raise KeyboardInterrupt
            yield index, fn(job_list[index])


def test_rows_hold_the_features_and_a_label_per_traversal(terrain, tmp_path):
    report = _make(terrain, tmp_path / "d")
    assert report.batches == BATCHES and report.rows == report.new_rows > BATCHES * MISSIONS
    header = (tmp_path / "d" / "rows.csv").read_text().splitlines()[0]
    assert header == ",".join(COLUMNS)
    data = load_dataset(tmp_path / "d")
    assert len(data) == report.rows and data.features.shape == (report.rows, len(FEATURES))
    assert set(np.unique(data.labels)) <= {0, 1}
    rows = np.loadtxt(tmp_path / "d" / "rows.csv", delimiter=",", skiprows=1)
    edges = rows[:, 3].astype(int)
    assert np.array_equal(rows[:, 7], terrain.max_slope[edges])  # the edge's own features
    assert np.array_equal(rows[:, 8], terrain.distance[edges])
    # a mission's weather is one, and the label follows the simulator's probability
    first = rows[(rows[:, 0] == 0) & (rows[:, 1] == 0)]
    assert len({tuple(r) for r in first[:, 4:7]}) == 1
    meta = json.loads((tmp_path / "d" / "dataset.json").read_text())
    assert meta["features"] == list(FEATURES) and meta["terrain"] == terrain.fingerprint()


def test_labels_agree_with_the_crossing_probability(terrain, tmp_path):
    _make(terrain, tmp_path / "d", batches=40)
    rows = np.loadtxt(tmp_path / "d" / "rows.csv", delimiter=",", skiprows=1)
    p = np.array([crossing_probability(terrain, Weather(*r[4:7]), [int(r[3])])[0]
                  for r in rows])
    # the mean label matches the mean probability (binomial: within 4 standard errors)
    error = np.sqrt(np.sum(p * (1 - p))) / len(p)
    assert abs(rows[:, 9].mean() - p.mean()) < 4 * error + 1e-9
    assert rows[p > 0.9, 9].mean() > 0.8 and rows[p < 0.05, 9].mean() < 0.15


def test_the_same_seed_gives_the_same_rows_and_another_seed_others(terrain, tmp_path):
    _make(terrain, tmp_path / "a")
    _make(terrain, tmp_path / "b")
    _make(terrain, tmp_path / "c", seed=2)
    text = {name: (tmp_path / name / "rows.csv").read_text() for name in "abc"}
    assert text["a"] == text["b"] != text["c"]


def test_an_interrupted_generation_resumes_without_loss_or_duplicates(terrain, tmp_path):
    _make(terrain, tmp_path / "full")
    part = tmp_path / "part"
    with pytest.raises(KeyboardInterrupt):
        _make(terrain, part, executor=InterruptedExecutor(finish=3))
    assert load_dataset(part).missions.size > 0
    # a batch cut while written: half a row and half an index line
    with (part / "rows.csv").open("a") as handle:
        handle.write("0,0,0,1,2.0,3")
    with (part / "batches.csv").open("a") as handle:
        handle.write("0,7")
    assert len(load_dataset(part)) < len(load_dataset(tmp_path / "full"))
    report = _make(terrain, part)
    assert report.new_batches == BATCHES - 3 and report.batches == BATCHES
    full, resumed = load_dataset(tmp_path / "full"), load_dataset(part)
    assert np.array_equal(full.features, resumed.features)
    assert np.array_equal(full.labels, resumed.labels)
    lines = (part / "rows.csv").read_text().splitlines()[1:]
    keys = [tuple(line.split(",")[:3]) for line in lines]
    assert len(keys) == len(set(keys)) == len(full)
    again = _make(terrain, part)  # nothing left to do
    assert again.new_batches == 0 and again.rows == len(full)


def test_more_batches_grow_the_data_set(terrain, tmp_path):
    _make(terrain, tmp_path / "d", batches=2)
    report = _make(terrain, tmp_path / "d", batches=5)
    assert (report.new_batches, report.batches) == (3, 5)
    _make(terrain, tmp_path / "e", batches=5)
    assert np.array_equal(load_dataset(tmp_path / "d").features,
                          load_dataset(tmp_path / "e").features)


def test_other_parameters_are_refused_on_an_existing_data_set(terrain, tmp_path):
    _make(terrain, tmp_path / "d", batches=1)
    with pytest.raises(InputError, match=r"dataset\.json: field 'walk': the data set was "
                                         r"made with walk 'mixed', now 'random'"):
        _make(terrain, tmp_path / "d", walk="random")
    with pytest.raises(InputError, match="field 'terrain'"):
        _make(generate_terrain(30, 1), tmp_path / "d")
    with pytest.raises(InputError, match="no feasibility data set here"):
        load_dataset(tmp_path / "empty")


def test_the_local_executor_makes_the_same_rows(pm, terrain, tmp_path):
    executor = build_executor(pm, "local", {"workers": 2, "progress": False}, source="test")
    _make(terrain, tmp_path / "pool", executor=executor)
    _make(terrain, tmp_path / "here")
    assert np.array_equal(load_dataset(tmp_path / "pool").features,
                          load_dataset(tmp_path / "here").features)
    assert np.array_equal(load_dataset(tmp_path / "pool").labels,
                          load_dataset(tmp_path / "here").labels)


@pytest.mark.parametrize("walk", ["shortest", "random"])
def test_each_walk_drives_paths_of_the_graph(terrain, tmp_path, walk):
    _make(terrain, tmp_path / walk, walk=walk, batches=2)
    rows = np.loadtxt(tmp_path / walk / "rows.csv", delimiter=",", skiprows=1)
    assert len(rows) >= 2 * MISSIONS
    if walk == "random":
        steps = rows[:, 2]
        assert steps.max() < 20
