"""Training data of the learned guidance (thesis §3.2.3, §3.3.3, §4.2.1), without torch.

Every example is checked against brute force over visit orders on all-pairs shortest
paths: its value is the optimum of its (sub)instance, going to its next mandatory
node first and to its first step first are both optimal.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from maneuver.errors import InputError
from maneuver.executors import build_executor
from maneuver.plugin_host import build_plugin_host
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.learning import teacher as teacher_module
from maneuver.problems.itinerary.learning.backwards_astar import (
    backwards_astar_examples,
    masks_to_bool,
)
from maneuver.problems.itinerary.learning.examples import ExampleSet
from maneuver.problems.itinerary.learning.teacher import (
    shard_path,
    teacher_examples,
    walk_examples,
)
from maneuver.problems.itinerary.learning.value_iteration import (
    DifficultySchedule,
    ReplayWindow,
    StateBatch,
    bellman_targets,
    exact_value,
    run_value_iteration,
    value_errors_by_size,
)
from maneuver.problems.itinerary.model import Graph
from maneuver.problems.itinerary.paths.shortest_paths import shortest_paths
from maneuver.problems.itinerary.solvers.brute_force import brute_force_order


def optimum(dist: np.ndarray, current: int, dest: int, mandatory) -> float:
    terminals = [int(current), *map(int, mandatory), int(dest)]
    return brute_force_order(dist[np.ix_(terminals, terminals)]).cost


def arc_cost(graph: Graph, u: int, v: int) -> float:
    lo, hi = graph.out_indptr[u], graph.out_indptr[u + 1]
    hits = np.flatnonzero(graph.out_indices[lo:hi] == v)
    assert hits.size, f"no arc {u}->{v}"
    return float(graph.out_weights[lo:hi][hits].min())


def check_against_brute_force(graph: Graph, examples: ExampleSet) -> None:
    """Value, next mandatory node and first step of every example are optimal."""
    dist = shortest_paths(graph).dist
    assert len(examples) > 0
    for i in range(len(examples)):
        current, dest = int(examples.current[i]), int(examples.dest[i])
        mandatory = np.flatnonzero(examples.mandatory[i]).tolist()
        best = optimum(dist, current, dest, mandatory)
        value = float(examples.value[i])
        assert value == pytest.approx(best, rel=1e-9, abs=1e-9), i
        nxt = int(examples.next_mandatory[i])
        if mandatory:
            rest = [m for m in mandatory if m != nxt]
            assert nxt in mandatory
            # ties: d(s) is the first node of SOME optimal order
            assert dist[current, nxt] + optimum(dist, nxt, dest, rest) == pytest.approx(best)
        else:
            assert nxt == -1
        step = int(examples.first_step[i])
        rest = [m for m in mandatory if m != step]
        assert arc_cost(graph, current, step) + optimum(dist, step, dest, rest) \
            == pytest.approx(best)


def tiny_examples(n: int = 5, size: int = 6, seed: int = 0) -> ExampleSet:
    rng = np.random.default_rng(seed)
    current = rng.integers(0, n, size).astype(np.int32)
    dest = ((current + 1) % n).astype(np.int32)
    mandatory = np.zeros((size, n), bool)
    nxt = np.full(size, -1, np.int32)
    for i in range(size):
        other = (int(current[i]) + 2) % n
        if i % 2:
            mandatory[i, other] = True
            nxt[i] = other
    return ExampleSet(current, dest, mandatory, nxt, dest.copy(), rng.random(size) * 10,
                      "f" * 64, n, "teacher", np.arange(size) // 2)


# -- ExampleSet -------------------------------------------------------------------------

def test_example_set_round_trip_keeps_every_array(tmp_path):
    examples = tiny_examples()
    path = examples.save(tmp_path / "a.npz", extra={"note": np.arange(3)})
    loaded, extra = ExampleSet.load_with_extra(path, expected_fingerprint="f" * 64)
    for name, array in examples.arrays().items():
        assert np.array_equal(getattr(loaded, name), array), name
        assert getattr(loaded, name).dtype == array.dtype
    assert (loaded.n, loaded.source, loaded.graph_fingerprint) == (5, "teacher", "f" * 64)
    assert np.array_equal(extra["note"], np.arange(3))
    assert not list(tmp_path.glob(".*tmp"))  # the atomic write left nothing behind


def _rewrite(path, **changes):
    with np.load(path, allow_pickle=False) as archive:
        data = {key: archive[key] for key in archive.files}
    for key, value in changes.items():
        if value is None:
            del data[key]
        else:
            data[key] = value
    np.savez(path, **data)


@pytest.mark.parametrize(("changes", "field"), [
    ({"value": None}, "value"),
    ({"current": np.zeros(6, np.int64)}, "current"),
    ({"mandatory": np.zeros((6, 4), bool)}, "mandatory"),
    ({"dest": np.full(6, 9, np.int32)}, "dest"),
    ({"next_mandatory": np.full(6, -1, np.int32)}, "next_mandatory"),
    ({"stray": np.zeros(1)}, "stray"),
    ({"source": np.array("oracle")}, "source"),
    ({"format_version": np.array(99)}, "format_version"),
])
def test_a_bad_example_file_is_refused_naming_file_and_field(tmp_path, changes, field):
    path = tiny_examples().save(tmp_path / "bad.npz")
    _rewrite(path, **changes)
    with pytest.raises(InputError) as caught:
        ExampleSet.load(path)
    assert caught.value.field == field
    assert str(path) in str(caught.value) and field in str(caught.value)


def test_examples_of_another_graph_and_garbage_files_are_refused(tmp_path):
    path = tiny_examples().save(tmp_path / "a.npz")
    with pytest.raises(InputError, match="another graph") as caught:
        ExampleSet.load(path, expected_fingerprint="0" * 64)
    assert caught.value.field == "graph_fingerprint"
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip")
    with pytest.raises(InputError, match=r"garbage\.npz"):
        ExampleSet.load(garbage)
    with pytest.raises(InputError, match="no such"):
        ExampleSet.load(tmp_path / "missing.npz")


def test_construction_refuses_inconsistent_examples():
    good = tiny_examples()
    arrays = good.arrays()
    mandatory = arrays["mandatory"].copy()
    mandatory[0, arrays["current"][0]] = True
    with pytest.raises(ValueError, match="mandatory"):
        ExampleSet(**{**arrays, "mandatory": mandatory}, graph_fingerprint="f" * 64, n=5,
                   source="teacher")


def test_split_keeps_each_root_instance_on_one_side():
    n, groups = 6, 50
    sizes = np.random.default_rng(3).integers(1, 6, groups)
    group = np.repeat(np.arange(groups), sizes)
    size = group.size
    current = (group % n).astype(np.int32)
    examples = ExampleSet(current, current, np.zeros((size, n), bool),
                          np.full(size, -1, np.int32), np.full(size, -1, np.int32),
                          np.zeros(size), "f" * 64, n, "teacher", group)
    train, validation = examples.split(0.8, seed=1)
    assert len(train) + len(validation) == size
    assert not set(train.group.tolist()) & set(validation.group.tolist())
    assert abs(len(train) / size - 0.8) < 0.1
    again, _ = examples.split(0.8, seed=1)
    assert np.array_equal(again.group, train.group)
    other, _ = examples.split(0.8, seed=2)
    assert not np.array_equal(other.group, train.group)


def test_concat_renumbers_groups_apart():
    a, b = tiny_examples(seed=1), tiny_examples(seed=2)
    both = ExampleSet.concat([a, b])
    assert len(both) == len(a) + len(b)
    assert not set(both.group[:len(a)].tolist()) & set(both.group[len(a):].tolist())
    with pytest.raises(ValueError, match="different graphs"):
        ExampleSet.concat([a, tiny_examples(n=6)])


# -- backwards A* -----------------------------------------------------------------------

def _count_states(n: int, largest: int) -> int:
    """States (start, M) with 1 <= |M| <= largest per dest, times n dests."""
    return n * sum(math.comb(n - 1, k) * (n - k) for k in range(1, largest + 1))


@pytest.mark.parametrize("directed", [False, True])
def test_backwards_astar_examples_are_optimal(directed):
    graph = (generators.random_connected_graph(7, 0.35, seed=4, directed=True) if directed
             else generators.terrain_graph(7, seed=3))
    stats: dict = {}
    examples = backwards_astar_examples(graph, seconds=None, max_mandatory=3,
                                        min_separation=1, stats=stats)
    assert examples.source == "backwards_astar"
    assert stats["complete"] and stats["max_mandatory"] == 3
    # the whole planning domain up to |M| = 3 is reached: every instance once
    assert len(examples) == _count_states(graph.n, 3)
    check_against_brute_force(graph, examples)


def test_min_separation_keeps_a_spread_subset():
    graph = generators.terrain_graph(7, seed=3)
    full = backwards_astar_examples(graph, seconds=None, max_mandatory=3, min_separation=1)
    spaced = backwards_astar_examples(graph, seconds=None, max_mandatory=3, min_separation=4)
    key = lambda e: {(int(c), int(d), m.tobytes()) for c, d, m in  # noqa: E731
                     zip(e.current, e.dest, e.mandatory, strict=True)}
    assert 0 < len(spaced) < len(full) / 2
    assert key(spaced) <= key(full)
    assert set(np.unique(spaced.mandatory.sum(axis=1)).tolist()) == {1, 2, 3}


def test_backwards_astar_budget_and_executor():
    graph = generators.terrain_graph(12, seed=5)
    stats: dict = {}
    cut = backwards_astar_examples(graph, seconds=None, max_states_per_dest=2048, stats=stats)
    assert not stats["complete"] and stats["popped"] <= 12 * (2048 + 1024)
    check_against_brute_force(graph, cut.subset(np.arange(0, len(cut), 97)))
    executor = build_executor(build_plugin_host(), "local", {"workers": 1, "progress": False},
                              source="test")
    remote = backwards_astar_examples(graph, seconds=None, max_states_per_dest=2048,
                                      executor=executor)
    for name, array in cut.arrays().items():
        assert np.array_equal(getattr(remote, name), array), name
    with pytest.raises(ValueError, match="min_separation"):
        backwards_astar_examples(graph, min_separation=0)


def test_masks_to_bool_matches_bits_above_62_nodes():
    masks = [0, 1, (1 << 70) | 4]
    out = masks_to_bool(masks, 71)
    assert out.shape == (3, 71)
    assert np.flatnonzero(out[2]).tolist() == [2, 70] and not out[0].any() and out[1, 0]
    assert np.array_equal(masks_to_bool([5, 2], 4), [[1, 0, 1, 0], [0, 1, 0, 0]])


# -- solver as teacher ------------------------------------------------------------------

def test_walk_examples_follow_lemma_1():
    # walk 0 1 2 1 3 on a path graph with weights 1, 2, 4; mandatory 2 and 3 (the dest)
    costs = {(0, 1): 1.0, (1, 2): 2.0, (2, 1): 2.0, (1, 3): 4.0}
    fields = walk_examples([0, 1, 2, 1, 3], [2], costs)
    assert fields["current"] == [0, 1, 2, 1]
    assert fields["remaining"] == [[2], [2], [], []]
    assert fields["next_mandatory"] == [2, 2, -1, -1]
    assert fields["first_step"] == [1, 2, 1, 3]
    assert fields["value"] == [9.0, 8.0, 6.0, 4.0]


@pytest.fixture(scope="module")
def terrain10():
    return generators.terrain_graph(10, seed=1)


def _local_executor():
    return build_executor(build_plugin_host(), "local", {"workers": 1, "progress": False},
                          source="test")


def _teach(graph, out_dir, **options):
    return teacher_examples(graph, gamma=1, deltas=[1, 2, 3], seed=7, time_limit=2.0,
                            executor=_local_executor(), out_dir=out_dir, progress=False,
                            batch_size=5, **options)


def test_teacher_examples_are_optimal_and_resume_writes_nothing(tmp_path, terrain10):
    data = _teach(terrain10, tmp_path)
    examples = data.examples
    assert examples.source == "teacher"
    shards = sorted(tmp_path.glob("shard-*.npz"))
    assert data.shards_written == len(shards) >= 2 and data.shards_reused == 0
    assert sum(data.generated.values()) == 27 and set(data.generated) == {1, 2, 3}
    assert data.solved == data.generated  # 2 s is plenty on 10 nodes
    check_against_brute_force(terrain10, examples)
    # one root example per solved instance, with the instance's full mandatory set
    roots = np.unique(examples.group, return_index=True)[1]
    assert roots.size == sum(data.solved.values())
    assert sorted(examples.mandatory[roots].sum(axis=1).tolist()) == [1] * 9 + [2] * 9 + [3] * 9
    # values fall along each walk
    for group in np.unique(examples.group):
        values = examples.value[examples.group == group]
        assert (np.diff(values) <= 1e-9).all()
    assert "optimally solved (27)" in data.table()

    stamps = {path: path.stat().st_mtime_ns for path in shards}
    again = _teach(terrain10, tmp_path)
    assert again.shards_written == 0 and again.shards_reused == len(shards)
    assert {path: path.stat().st_mtime_ns for path in shards} == stamps
    for name, array in examples.arrays().items():
        assert np.array_equal(getattr(again.examples, name), array), name
    assert again.generated == data.generated and again.solved == data.solved

    with pytest.raises(InputError, match="other parameters") as caught:
        teacher_examples(terrain10, gamma=1, deltas=[1, 2, 3], seed=8, time_limit=2.0,
                         out_dir=tmp_path, progress=False, batch_size=5)
    assert "shard-00000.npz" in str(caught.value)


def test_an_interrupted_teacher_keeps_finished_shards(tmp_path, terrain10, monkeypatch):
    real = teacher_module.solve_batch
    calls = []

    def flaky(batch):
        calls.append(batch.first_instance)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(batch)

    monkeypatch.setattr(teacher_module, "solve_batch", flaky)
    with pytest.raises(KeyboardInterrupt):
        _teach(terrain10, tmp_path)
    kept = sorted(path.name for path in tmp_path.glob("shard-*.npz"))
    assert kept == ["shard-00000.npz", "shard-00001.npz"]
    assert not list(tmp_path.glob(".*"))
    monkeypatch.setattr(teacher_module, "solve_batch", real)
    resumed = _teach(terrain10, tmp_path)
    assert resumed.shards_reused == 2 and resumed.shards_written >= 1
    fresh = _teach(terrain10, tmp_path / "fresh")
    for name, array in fresh.examples.arrays().items():
        assert np.array_equal(getattr(resumed.examples, name), array), name
    assert shard_path(tmp_path, 0).exists()


def test_unproven_instances_are_discarded_and_counted(terrain10, monkeypatch):
    class Unproven:
        def solve(self, mission):
            from maneuver.result import Result, Status

            return Result(status=Status.FEASIBLE, objective=1.0, stats={})

    monkeypatch.setattr(teacher_module, "_stack", lambda name, limit: Unproven())
    data = teacher_examples(terrain10, gamma=1, deltas=[2], seed=7, progress=False)
    assert data.generated == {2: 9} and data.solved == {2: 0} and len(data.examples) == 0


# -- value iteration --------------------------------------------------------------------

class ExactModel:
    """Looks every state's optimum up (brute force): Eq. 4.2 must give it back."""

    def __init__(self, graph):
        self.dist = shortest_paths(graph).dist
        self.steps = 0

    def predict(self, states: StateBatch) -> np.ndarray:
        return np.array([exact_value(self.dist, c, d, np.flatnonzero(m))
                         for c, d, m in zip(*states, strict=True)])

    def train_step(self, states, targets) -> float:
        self.steps += 1
        return float(np.mean((self.predict(states) - targets) ** 2))


class TableModel:
    """Tabular value: a training step writes the targets in."""

    def __init__(self):
        self.table: dict = {}

    def _key(self, c, d, m):
        return int(c), int(d), m.tobytes()

    def predict(self, states):
        return np.array([self.table.get(self._key(c, d, m), 0.0)
                         for c, d, m in zip(*states, strict=True)])

    def train_step(self, states, targets):
        loss = 0.0
        for c, d, m, y in zip(*states, targets, strict=True):
            key = self._key(c, d, m)
            loss += (self.table.get(key, 0.0) - y) ** 2
            self.table[key] = float(y)
        return loss / len(targets)


def _random_states(graph, count, largest, seed):
    missions = generators.uniform_instances(graph, count, (0, largest), seed=seed)
    mandatory = np.zeros((count, graph.n), bool)
    for row, mission in enumerate(missions):
        mandatory[row, mission.required_indices] = True
    return StateBatch(np.array([m.start_index for m in missions], np.int32),
                      np.array([m.dest_index for m in missions], np.int32), mandatory)


@pytest.mark.parametrize("directed", [False, True])
def test_bellman_targets_of_the_exact_value_are_the_exact_value(directed):
    graph = (generators.random_connected_graph(8, 0.3, seed=2, directed=True) if directed
             else generators.terrain_graph(8, seed=2))
    model = ExactModel(graph)
    states = _random_states(graph, 40, 4, seed=5)
    exact = model.predict(states)
    assert np.allclose(bellman_targets(graph, model, states, gamma=1.0), exact)
    discounted = bellman_targets(graph, model, states, gamma=0.9)
    assert (discounted <= exact + 1e-9).all() and (discounted < exact - 1e-9).any()


def test_bellman_target_of_a_last_step_is_the_arc_cost():
    graph = Graph.from_edges([0, 1, 2], [(0, 1, 2.0), (1, 2, 3.0)])

    class Huge:
        def predict(self, states):
            return np.full(states.current.shape[0], 1e6)

    one = StateBatch(np.array([1], np.int32), np.array([2], np.int32), np.zeros((1, 3), bool))
    # successors: (0, 2, {}) priced 1e6 and the termination state (2, 2, {}) priced 0
    assert bellman_targets(graph, Huge(), one, gamma=0.9)[0] == 3.0


def test_window_drops_the_oldest_pairs():
    window = ReplayWindow(3, 4)
    for value in range(5):
        window.add(value % 4, 0, np.zeros(4, bool), float(value))
    assert len(window) == 3 and sorted(window.target.tolist()) == [2.0, 3.0, 4.0]
    _, targets = window.sample(10, np.random.default_rng(0))
    assert set(targets.tolist()) <= {2.0, 3.0, 4.0}


def test_schedule_grows_size_and_distance():
    schedule = DifficultySchedule(max_mandatory=4, level_every=10, spread=1)
    graph = generators.terrain_graph(20, seed=1)
    to_dest = shortest_paths(graph).dist[:, 0]
    rng = np.random.default_rng(0)
    early = [schedule.draw(t, to_dest, 0, rng) for t in range(10)]
    late = [schedule.draw(t, to_dest, 0, rng) for t in range(40, 60)]
    assert {m.size for _, m in early} == {0}
    assert {m.size for _, m in late} <= {3, 4} and max(m.size for _, m in late) == 4
    assert all(start != 0 for start, m in early)  # a termination state is redrawn
    assert np.mean([to_dest[s] for s, _ in early]) < np.mean([to_dest[s] for s, _ in late])


def test_value_iteration_with_the_exact_model_targets_the_optimum():
    graph = generators.terrain_graph(7, seed=2)
    model = ExactModel(graph)
    history = run_value_iteration(graph, model, steps=60, window=20, batch=4, gamma=1.0,
                                  seed=0, progress=False,
                                  schedule=DifficultySchedule(max_mandatory=3, level_every=15))
    assert len(history) == 60 and model.steps == 60
    assert set(history.k) == {0, 1, 2, 3}
    assert history.window[-1] == 20
    assert np.allclose(history.loss, 0.0)  # the targets are the exact values


def test_tabular_value_iteration_learns_small_instances():
    graph = generators.terrain_graph(6, seed=2)
    model = TableModel()
    run_value_iteration(graph, model, steps=8000, window=20, batch=4, gamma=1.0, seed=0,
                        progress=False,
                        schedule=DifficultySchedule(max_mandatory=2, level_every=1300))
    missions = generators.uniform_instances(graph, 60, (0, 2), seed=3)
    errors = value_errors_by_size(graph, model, missions)
    assert set(errors) == {0, 1, 2}
    assert errors[0].worst < 1e-9 and errors[1].worst < 1e-9
    assert value_errors_by_size(graph, ExactModel(graph), missions)[2].worst < 1e-9
    untrained = value_errors_by_size(graph, TableModel(), missions)
    assert untrained[1].mean == pytest.approx(1.0)


def test_value_iteration_stops_at_its_deadline():
    graph = generators.terrain_graph(6, seed=2)
    history = run_value_iteration(graph, TableModel(), steps=1000, window=10, batch=2,
                                  seed=0, progress=False, deadline=0.0)
    assert len(history) == 0 and history.stopped == "deadline"
