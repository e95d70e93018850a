"""Training data by randomized simulations (thesis §6.2.5) and its dataset file."""

from __future__ import annotations

import json
from fractions import Fraction

import pytest

from maneuver.budget import Budget
from maneuver.errors import InputError
from maneuver.plugins.backends.temporal.dispatch import solve_dtn
from maneuver.plugins.executors.local import LocalExecutor, LocalExecutorConfig
from maneuver.problems.dtnu.generators import GeneratorConfig
from maneuver.problems.dtnu.learning import simulations
from maneuver.problems.dtnu.learning.dataset import (
    WAIT,
    Dataset,
    open_for_append,
    read_dataset,
)
from maneuver.problems.dtnu.learning.simulations import (
    RandomChildOrder,
    dtnu_for_index,
    generate_examples,
    simulate_dtnu,
)
from maneuver.problems.dtnu.model import DTNU, Conjunct, Constraint
from maneuver.problems.dtnu.solvers.ordering import order_progress_first
from maneuver.problems.dtnu.solvers.rtdc import solve_rtdc
from maneuver.problems.dtnu.solvers.state import compile_dtnu
from maneuver.problems.dtnu.solvers.tree_search import RtdcTreeProblem

#: Small DTNUs: every child is decided in its first exploration, well within TAU.
SMALL = GeneratorConfig(controllables=(4, 6), uncontrollables=(1, 2), disjuncts=(1, 3),
                        link_intervals=(1, 2), bounds=(0, 30))
#: Smaller still, for the tests of the file (they simulate dozens of DTNUs).
TINY = GeneratorConfig(controllables=(3, 4), uncontrollables=(1, 1), disjuncts=(1, 2),
                       link_intervals=(1, 1), bounds=(0, 20))
TAU = 20.0


def serial() -> LocalExecutor:
    return LocalExecutor(LocalExecutorConfig(workers=1, progress=False))


def decided(example) -> bool:
    return all(o.outcome != "timed_out" for o in example.outcomes)


def comparable(example) -> tuple:
    return (example.labels, example.wait_label,
            [(o.action, o.outcome, o.explorations, o.nodes, o.strategy_nodes)
             for o in example.outcomes])


@pytest.fixture(scope="module")
def examples():
    return [simulate_dtnu(dtnu_for_index(11, i, SMALL), nu=3, tau=TAU, seed=i, index=i)
            for i in range(8)]


def test_same_seed_gives_the_same_dtnus_and_labels(examples):
    assert all(decided(e) for e in examples)
    for example in examples[:4]:
        again = simulate_dtnu(dtnu_for_index(11, example.index, SMALL), nu=3, tau=TAU,
                              seed=example.index, index=example.index)
        assert again.dtnu == example.dtnu
        assert comparable(again) == comparable(example)
    assert dtnu_for_index(11, 3, SMALL) == dtnu_for_index(11, 3, SMALL)
    assert dtnu_for_index(11, 3, SMALL) != dtnu_for_index(12, 3, SMALL)


def test_examples_follow_the_data_contract(examples):
    labels = [v for e in examples for v in e.labels.values()]
    assert 0 in labels and 1 in labels  # the sample is not one-sided
    for example in examples:
        assert set(example.labels) == set(example.dtnu.controllables)  # nothing executed yet
        assert example.wait_label is not None
        assert [o.action for o in example.outcomes][-1] == WAIT
        for outcome in example.outcomes:
            if outcome.outcome == "proved_true":
                assert outcome.validated is True and outcome.strategy_nodes >= 1
            assert outcome.explorations == 1  # decided at once: the others are called off


def test_children_never_settled_are_labelled_0_after_nu_explorations():
    dtnu = dtnu_for_index(0, 1)  # default sizes: 15 controllables, 3 uncontrollables
    example = simulate_dtnu(dtnu, nu=2, tau=TAU, seed=0, node_limit=200)
    cut = [o for o in example.outcomes if o.outcome == "timed_out"]
    assert cut, example.outcomes
    for outcome in cut:
        assert outcome.label == 0 and outcome.explorations == 2 and outcome.nodes >= 2 * 200
    for outcome in example.outcomes:
        if outcome.outcome == "proved_false":
            assert outcome.nodes <= 200 * outcome.explorations
    assert example.labels == {o.action: o.label for o in example.outcomes if o.action != WAIT}


def test_a_progress_first_exploration_gives_the_same_labels(examples):
    for example in examples[:4]:
        guided = simulate_dtnu(example.dtnu, nu=3, tau=TAU, seed=example.index,
                               first_exploration="progress_first")
        assert (guided.labels, guided.wait_label) == (example.labels, example.wait_label)
    with pytest.raises(ValueError, match="first_exploration"):
        simulate_dtnu(examples[0].dtnu, seed=0, first_exploration="best")


class FirstAtRoot:
    """The root d-OR node explores ``action`` first; every other node progress first."""

    def __init__(self, action: str) -> None:
        self.action = action

    def prepare(self, compiled):
        calls = []

        def order(view):
            ranked = list(order_progress_first(view))
            if not calls:
                calls.append(view)
                ranked.sort(key=lambda a: (a.timepoint or WAIT) != self.action)
            return ranked

        return order


def leaf(dtn, deadline=None):
    return solve_dtn(dtn, deadline, "auto")


def fixed_first(dtnu: DTNU, action: str):
    return solve_rtdc(dtnu, Budget(time_limit=60).start(), leaf_solver=leaf,
                      child_order=FirstAtRoot(action), strong_check=False, widen=False)


def scheduled_now(dtnu: DTNU, name: str) -> DTNU:
    """The sub-DTNU whose first action must be executing ``name`` at time 0."""
    pin = Constraint((Conjunct(name, None, Fraction(0), Fraction(0)),))
    return DTNU(dtnu.controllables, dtnu.uncontrollables, (*dtnu.constraints, pin),
                dtnu.links, name=dtnu.name)


def test_labels_agree_with_the_normal_search(examples):
    checked = {"proved_true": 0, "proved_false": 0, "searched_false": 0}
    for example in examples:
        for outcome in example.outcomes:
            checked[outcome.outcome] += 1
            checked["searched_false"] += outcome.outcome == "proved_false" and outcome.nodes > 1
            found = fixed_first(example.dtnu, outcome.action)
            strategy = found.strategy
            if outcome.outcome == "proved_true":
                # the search that tries this action first keeps it
                assert found.status == "controllable"
                if outcome.action == WAIT:
                    assert strategy.schedule == () and strategy.end is not None
                else:
                    assert strategy.schedule[0] == outcome.action
                    pinned = solve_rtdc(scheduled_now(example.dtnu, outcome.action),
                                        Budget(time_limit=60).start(), leaf_solver=leaf)
                    assert pinned.status == "controllable"
            else:
                # no strategy of the search starts with this action
                if found.status == "controllable":
                    assert outcome.action not in strategy.schedule
                    if outcome.action == WAIT:
                        assert strategy.schedule != ()
                else:
                    assert found.status == "not_controllable"
                if outcome.action != WAIT:
                    pinned = solve_rtdc(scheduled_now(example.dtnu, outcome.action),
                                        Budget(time_limit=60).start(), leaf_solver=leaf,
                                        strong_check=False, widen=False)
                    assert pinned.status == "not_controllable"
    assert checked["proved_true"] and checked["searched_false"]  # not only dead children


def root_view(dtnu: DTNU):
    """The root d-OR node as a child order sees it."""
    compiled = compile_dtnu(dtnu)
    views = []
    tree = RtdcTreeProblem(compiled, leaf, Budget().start(),
                           lambda view: views.append(view) or view.actions)
    (d_or,) = tree.expand(tree.root()).children
    list(tree.expand(d_or).children)
    return compiled, views[0]


def test_random_child_order_is_a_seeded_permutation():
    compiled, view = root_view(dtnu_for_index(11, 0, SMALL))
    orders = {seed: tuple(RandomChildOrder(seed).prepare(compiled)(view)) for seed in range(6)}
    for order in orders.values():
        assert sorted(order, key=repr) == sorted(view.actions, key=repr)
    assert len(set(orders.values())) > 1
    assert orders[3] == tuple(RandomChildOrder(3).prepare(compiled)(view))


def test_a_root_that_is_a_leaf_has_no_labels():
    dtnu = DTNU(("a1",), (), (Constraint((Conjunct("a1", None, Fraction(0), Fraction(5)),)),),
                ())
    example = simulate_dtnu(dtnu, nu=2, tau=1.0, seed=0)
    assert example.labels == {} and example.wait_label is None and example.outcomes == ()


# -- the dataset file ---------------------------------------------------------------


def generate(path, count, **options):
    options = {"seed": 5, "sizes": TINY, "nu": 2, "tau": TAU, "progress": False, **options}
    return generate_examples(count, out_path=path, executor=serial(), **options)


def test_resume_neither_loses_nor_duplicates(tmp_path, monkeypatch):
    path = tmp_path / "data.jsonl"
    real = simulations.run_job
    calls = []

    def interrupted(job):
        calls.append(job.index)
        if len(calls) > 6:
            raise KeyboardInterrupt
        return real(job)

    monkeypatch.setattr(simulations, "run_job", interrupted)
    with pytest.raises(KeyboardInterrupt):
        generate(path, 10)
    assert sorted(read_dataset(path).indices()) == list(range(6))
    monkeypatch.setattr(simulations, "run_job", real)
    stats = generate(path, 10)
    assert (stats.skipped, stats.dtnus, stats.total) == (6, 4, 10)
    data = read_dataset(path)
    assert sorted(e.index for e in data.examples) == list(range(10))
    for example in data.examples:  # DTNU i is always the same for the seed
        assert example.dtnu == dtnu_for_index(5, example.index, TINY)
    assert generate(path, 10).dtnus == 0  # nothing left to do
    assert len(read_dataset(path).examples) == 10


def test_the_file_round_trips(tmp_path, examples):
    path = tmp_path / "data.jsonl"
    generate(path, 3)
    data = read_dataset(path)
    assert data.parameters["nu"] == 2 and data.parameters["sizes"]["controllables"] == [3, 4]
    for example in data.examples:
        fresh = simulate_dtnu(dtnu_for_index(5, example.index, TINY), nu=2, tau=TAU,
                              seed=example.seed, index=example.index)
        assert example.dtnu == fresh.dtnu
        assert comparable(example) == comparable(fresh)


def test_a_torn_last_line_is_dropped_and_cut_before_resuming(tmp_path, capsys):
    path = tmp_path / "data.jsonl"
    generate(path, 4)
    lines = path.read_text().splitlines(keepends=True)
    intact = "".join(lines[:4])  # the header and indices 0, 1, 2
    path.write_text(intact + lines[4][:40])  # a crash in the middle of index 3
    data = read_dataset(path)
    assert data.torn and sorted(data.indices()) == [0, 1, 2]
    assert "torn last line" in capsys.readouterr().err
    path.write_text(intact + lines[4][:40] + "\n")  # torn but with its line break
    assert read_dataset(path).torn
    assert generate(path, 4).dtnus == 1
    data = read_dataset(path)
    assert not data.torn and sorted(data.indices()) == [0, 1, 2, 3]
    text = path.read_text()
    assert text.startswith(intact) and json.loads(text[len(intact):])["index"] == 3


def test_malformed_lines_are_refused_with_line_and_field(tmp_path):
    path = tmp_path / "data.jsonl"
    generate(path, 3)
    header, first, *rest = path.read_text().splitlines()
    record = json.loads(first)
    name = next(iter(record["labels"]))
    record["labels"][name] = 2
    path.write_text("\n".join([header, json.dumps(record), *rest]) + "\n")
    with pytest.raises(InputError, match=rf"line 2: field 'labels\.{name}': expected the label"):
        read_dataset(path)
    path.write_text("\n".join([header, "{not json", *rest]) + "\n")
    with pytest.raises(InputError, match="line 2: not valid JSON"):
        read_dataset(path)
    record = json.loads(first)
    del record["tau"]
    path.write_text("\n".join([header, json.dumps(record), *rest]) + "\n")
    with pytest.raises(InputError, match="line 2: field 'tau': missing"):
        read_dataset(path)
    record = json.loads(first)
    record["dtnu"] = record["dtnu"].replace('"controllables"', '"controlables"')
    path.write_text("\n".join([header, json.dumps(record), *rest]) + "\n")
    with pytest.raises(InputError, match="line 2, field 'dtnu'"):
        read_dataset(path)
    path.write_text("\n".join([header, first, *rest, first]) + "\n")
    with pytest.raises(InputError, match=r"line 5: field 'index': index \d+ already on line 2"):
        read_dataset(path)
    with pytest.raises(InputError, match="header"):
        path.write_text(first + "\n")
        read_dataset(path)


def test_resuming_with_other_parameters_is_refused(tmp_path):
    path = tmp_path / "data.jsonl"
    generate(path, 2)
    before = path.read_text()
    for change in ({"nu": 3}, {"tau": 1.0}, {"seed": 6}, {"first_exploration": "progress_first"},
                   {"sizes": GeneratorConfig(controllables=(3, 5), uncontrollables=(1, 1))}):
        with pytest.raises(InputError) as caught:
            generate(path, 4, **change)
        assert "\n" not in str(caught.value) and "parameters" in str(caught.value)
    assert path.read_text() == before


def test_split_is_disjoint_complete_and_seeded(tmp_path):
    path = tmp_path / "data.jsonl"
    generate(path, 10)
    data = read_dataset(path)
    train, validation = data.split(0.8, seed=1)
    assert (len(train.examples), len(validation.examples)) == (8, 2)
    assert train.indices() | validation.indices() == set(range(10))
    assert not train.indices() & validation.indices()
    shuffled = Dataset(data.parameters, list(reversed(data.examples)))
    assert shuffled.split(0.8, seed=1)[1].indices() == validation.indices()
    assert {frozenset(data.split(0.8, seed=s)[1].indices()) for s in range(5)} != {
        frozenset(validation.indices())}
    with pytest.raises(ValueError):
        data.split(1.0)


def test_a_new_file_gets_the_header(tmp_path):
    path = tmp_path / "new.jsonl"
    existing, writer = open_for_append(path, {"seed": 1, "nu": 2})
    writer.close()
    assert existing.examples == []
    assert read_dataset(path).parameters == {"seed": 1, "nu": 2}
