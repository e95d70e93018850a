"""Policy-gradient training of the GCN with 2-opt (thesis §4.3.2, Algorithm 3) and the
fast recursive GCN order it runs on (§3.3.2.2): the fast order is the model's order,
the update moves the policy toward the better converged order, the window is a FIFO
of its size, ``C_t(|M|)`` steps per instance, interruption and exact resume, and the
command's checkpoint loads in the ``gcn_order`` heuristic.  Tiny graphs and networks."""

from __future__ import annotations

import io
import itertools

import numpy as np
import pytest

from maneuver.testing import needs_extra

torch = needs_extra("torch", "learn")

from maneuver.budget import Budget  # noqa: E402
from maneuver.cli.main import build_parser  # noqa: E402
from maneuver.errors import InputError, ManeuverError  # noqa: E402
from maneuver.plugins.learning import ModelOptions  # noqa: E402
from maneuver.plugins.learning.checkpoints import CheckpointMetadata  # noqa: E402
from maneuver.plugins.learning.models import LoadedModel  # noqa: E402
from maneuver.problems.itinerary import generators  # noqa: E402
from maneuver.problems.itinerary.learning.fast_order import (  # noqa: E402
    FastGuidedOrder,
    graph_inputs,
)
from maneuver.problems.itinerary.learning.networks import (  # noqa: E402
    AGNOSTIC,
    GuidedOrder,
    build_itinerary_gcn,
    default_hyperparameters,
    load_agnostic_model,
)
from maneuver.problems.itinerary.learning.policy_gradient import (  # noqa: E402
    PairWindow,
    PolicyGradientConfig,
    batch_loss,
    decompose,
    steps_for,
    train_policy_gradient,
    window_path,
)
from maneuver.problems.itinerary.paths.prepared import prepare  # noqa: E402
from maneuver.problems.itinerary.paths.shortest_paths import shortest_paths  # noqa: E402
from maneuver.problems.itinerary.paths.terminals import order_cost  # noqa: E402
from maneuver.testing import plugin_host_for_tests  # noqa: E402

TINY = {"width": 8, "depth": 2, "dropout": 0.0}


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def spread_network(seed: int, batch_norm: bool = True, width: int = 16, depth: int = 3,
                   dropout: float = 0.1):
    """An untrained agnostic node-head network whose logits are far apart (output
    layer scaled, batch-norm statistics randomised): no near-ties, so any difference
    between two implementations shows in the order."""
    torch.manual_seed(seed)
    hyper = default_hyperparameters(AGNOSTIC, head="node", width=width, depth=depth,
                                    batch_norm=batch_norm, dropout=dropout)
    module = build_itinerary_gcn(**hyper)
    with torch.no_grad():
        module.output[-1].weight.mul_(50.0)
        for norm in module.norms or []:
            norm.running_mean.uniform_(-0.5, 0.5)
            norm.running_var.uniform_(0.5, 2.0)
    module.eval()
    metadata = CheckpointMetadata(architecture=AGNOSTIC, problem="itinerary",
                                  hyperparameters=hyper)
    return module, LoadedModel(module=module, metadata=metadata, location="memory",
                               device=torch.device("cpu"))


GRAPHS = [
    lambda: generators.random_connected_graph(40, 0.15, seed=1),
    lambda: generators.random_connected_graph(30, 0.2, seed=2, directed=True),
    lambda: generators.terrain_graph(35, seed=3),
]


@pytest.mark.parametrize("make_graph", GRAPHS)
@pytest.mark.parametrize("batch_norm", [True, False])
def test_fast_order_is_guided_orders_order(make_graph, batch_norm):
    graph = make_graph()
    module, model = spread_network(7, batch_norm=batch_norm)
    missions = generators.uniform_instances(graph, 5, (3, graph.n - 2), seed=11)
    starts = [m.start_index for m in missions]
    dests = [m.dest_index for m in missions]
    mandatory = [m.required_indices for m in missions]
    # a mandatory list holding the start and the destination too: both drop them
    mandatory[0] = np.concatenate([mandatory[0], [starts[0], dests[0]]])
    expected = GuidedOrder(model).orders(graph, starts, dests, mandatory)
    fast = FastGuidedOrder.from_model(model)
    together = fast.orders(graph, starts, dests, mandatory)
    for i, order in enumerate(expected):
        np.testing.assert_array_equal(together[i], order)
        np.testing.assert_array_equal(fast.order(graph, starts[i], dests[i], mandatory[i]),
                                      order)
    assert module.training is False


def test_fast_logits_match_the_network_forward():
    graph = GRAPHS[0]()
    module, model = spread_network(3)
    remaining = np.zeros((2, graph.n), bool)
    remaining[0, [4, 9, 12, 30]] = True
    remaining[1, 5:25] = True
    current, dest = np.array([0, 1]), np.array([2, 3])
    reference, _ = GuidedOrder(model).forward(graph, current, dest, remaining)
    with torch.no_grad():
        fast = FastGuidedOrder(module).logits(graph_inputs(graph), current, dest, remaining)
    allowed = torch.from_numpy(remaining)
    torch.testing.assert_close(fast[allowed], reference[allowed], rtol=1e-5, atol=1e-5)
    assert torch.isinf(fast[~allowed]).all()


def test_training_loss_is_the_network_forward_loss():
    """The gradient steps' loss (train mode: batch statistics) equals the module's own
    forward pass on the same batch, masked to the remaining nodes."""
    graph = GRAPHS[0]()
    module, _ = spread_network(5, dropout=0.0)  # dropout would draw other masks
    module.train()
    current, dest, masks, labels = decompose(0, 1, np.array([5, 9, 3, 20, 14]), graph.n)
    loss = batch_loss(module, graph, current, dest, masks, labels, torch.device("cpu"))
    features = graph_inputs(graph).features(current, dest, masks)
    dense = graph_inputs(graph).dense
    logits = module(torch.from_numpy(features), dense)
    log_p = torch.log_softmax(logits.masked_fill(~torch.from_numpy(masks), float("-inf")), 1)
    expected = -log_p.gather(1, torch.from_numpy(labels)[:, None]).mean()
    torch.testing.assert_close(loss, expected, rtol=1e-5, atol=1e-5)


# -- pairs and the window --------------------------------------------------------------

def test_decompose_gives_the_sub_instances_of_the_order():
    current, dest, masks, labels = decompose(7, 8, np.array([3, 1, 5]), 10)
    np.testing.assert_array_equal(current, [7, 3])
    np.testing.assert_array_equal(dest, [8, 8])
    np.testing.assert_array_equal(labels, [3, 1])  # the last (one choice) left out
    assert np.flatnonzero(masks[0]).tolist() == [1, 3, 5]
    assert np.flatnonzero(masks[1]).tolist() == [1, 5]


def test_window_is_a_fifo_of_its_size_and_round_trips(tmp_path):
    window = PairWindow(5, 12)

    def pairs(labels):
        labels = np.asarray(labels)
        masks = np.zeros((labels.size, 12), bool)
        masks[np.arange(labels.size), labels] = True
        masks[:, 11] = True
        return labels + 100, np.full(labels.size, 11), masks, labels

    window.add(*pairs([0, 1, 2]))
    assert len(window) == 3
    window.add(*pairs([3, 4, 5, 6]))
    assert len(window) == 5 and window.added == 7
    held = window.pairs(window.oldest_first())
    assert held[3].tolist() == [2, 3, 4, 5, 6]  # the two oldest dropped
    assert held[0].tolist() == [102, 103, 104, 105, 106]
    assert held[2][:, 11].all() and held[2][np.arange(5), held[3]].all()
    assert held[2].sum() == 10
    window.save(tmp_path / "w.npz")
    again = PairWindow.load(tmp_path / "w.npz", capacity=5, n=12)
    assert again.added == 7 and len(again) == 5
    for mine, theirs in zip(held, again.pairs(again.oldest_first()), strict=True):
        np.testing.assert_array_equal(mine, theirs)
    again.add(*pairs([7, 8, 9, 10, 1, 2, 3, 4]))  # more than fits: the last five
    assert again.pairs(again.oldest_first())[3].tolist() == [10, 1, 2, 3, 4]
    with pytest.raises(InputError, match="capacity"):
        PairWindow.load(tmp_path / "w.npz", capacity=6, n=12)
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(InputError, match="not a readable window file"):
        PairWindow.load(tmp_path / "bad.npz", capacity=5, n=12)


def test_steps_per_instance():
    assert steps_for(7, 10) == 70
    assert steps_for(300, 0.05) == 15
    assert steps_for(3, 0.01) == 1


# -- the loop --------------------------------------------------------------------------

def quiet():
    return {"progress": False, "stream": io.StringIO()}


def small_graph():
    return generators.random_connected_graph(14, 0.3, seed=4)


def config(**overrides):
    values = {"mandatory": (3, 6), "window": 1000, "steps_per_node": 1.0, "batch": 8,
              "lr": 1e-3, "seed": 3, "hyperparameters": TINY, "save_every": 2,
              "max_instances": 3}
    values.update(overrides)
    return PolicyGradientConfig(**values)


def test_steps_window_and_counters(tmp_path):
    graph = small_graph()
    report = train_policy_gradient(graph, config(steps_per_node=2.0, window=10,
                                                 max_instances=4),
                                   checkpoint_path=tmp_path / "m.pt", **quiet())
    assert report.instances == 4 and len(report.history) == 4
    assert [r["steps"] for r in report.history] == [2 * r["mandatory"]
                                                    for r in report.history]
    assert report.steps == sum(2 * r["mandatory"] for r in report.history)
    pairs = sum(r["mandatory"] - 1 for r in report.history)
    assert pairs > 10 and report.window == 10  # the FIFO kept its size
    assert report.gcn_better == sum(r["gcn_better"] for r in report.history)
    assert all(r["gcn_cost"] > 0 and r["random_cost"] > 0 for r in report.history)
    assert report.stopped == "instances"
    assert window_path(tmp_path / "m.pt").is_file() and report.resume_file.is_file()


def brute_force(costs, pick=min):
    k = costs.shape[0] - 2
    return pick(itertools.permutations(range(1, k + 1)), key=lambda o: order_cost(costs, o))


class GcnWorstRandomOptimal:
    """A fake local search: the first call of each instance (from the GCN's order)
    "converges" to the worst order, the second (from the shuffle) to the optimum, so
    the random start's converged order is the better one."""

    def __init__(self) -> None:
        self.calls = 0
        self.best: list[tuple[int, ...]] = []

    def __call__(self, costs, order):
        self.calls += 1
        if self.calls % 2:
            return brute_force(costs, max)
        self.best.append(brute_force(costs))
        return self.best[-1]


def first_node_log_probability(module, graph, start, dest, mandatory, node):
    remaining = np.zeros((1, graph.n), bool)
    remaining[0, mandatory] = True
    with torch.no_grad():
        logits = FastGuidedOrder(module).logits(graph_inputs(graph), np.array([start]),
                                                np.array([dest]), remaining)
    return float(torch.log_softmax(logits[0], 0)[node])


def test_an_update_moves_the_policy_toward_the_better_converged_order(tmp_path):
    graph = small_graph()
    improve = GcnWorstRandomOptimal()
    settings = config(max_instances=1, steps_per_node=10.0, lr=1e-2, mandatory=(5, 5))
    report = train_policy_gradient(graph, settings, checkpoint_path=tmp_path / "m.pt",
                                   improve=improve, **quiet())
    row = report.history[0]
    assert row["random_cost"] < row["gcn_cost"] and not row["gcn_better"]
    window = PairWindow.load(window_path(tmp_path / "m.pt"), capacity=1000, n=graph.n)
    current, dest, masks, labels = window.pairs(window.oldest_first())
    start, first = int(current[0]), int(labels[0])
    mandatory = np.flatnonzero(masks[0])
    # the kept pairs walk the random start's converged (optimal) order
    last = sorted(set(mandatory.tolist()) - set(labels.tolist()))
    assert len(last) == 1 and len(labels) == 4
    walk = [start, *labels.tolist(), last[0], int(dest[0])]
    dist = shortest_paths(graph).dist
    assert sum(dist[a, b] for a, b in itertools.pairwise(walk)) == row["random_cost"]
    torch.manual_seed(settings.seed)  # the network before the update
    before = build_itinerary_gcn(**default_hyperparameters(AGNOSTIC, head="node", **TINY))
    after = load_agnostic_model(ModelOptions(checkpoint=str(tmp_path / "m.pt"))).module
    was = first_node_log_probability(before, graph, start, int(dest[0]), mandatory, first)
    now = first_node_log_probability(after, graph, start, int(dest[0]), mandatory, first)
    assert now > was


class InterruptAt:
    """Raise KeyboardInterrupt on the local search of instance ``instance``."""

    def __init__(self, instance: int) -> None:
        from maneuver.problems.itinerary.learning.policy_gradient import converged_two_opt

        # the trainer's own default, so that the runs compared are the same run
        self.instance, self.calls, self.two_opt = instance, 0, converged_two_opt

    def __call__(self, costs, order):
        self.calls += 1
        if self.calls == 2 * self.instance - 1:
            raise KeyboardInterrupt
        return self.two_opt(costs, order)


def same_run(first, second, tmp_path, a="a", b="b"):
    keys = ("mandatory", "gcn_cost", "random_cost", "steps", "loss")
    assert [[r[k] for k in keys] for r in first.history] == [[r[k] for k in keys]
                                                             for r in second.history]
    assert first.window == second.window and first.steps == second.steps
    left = torch.load(tmp_path / f"{a}.resume.pt", weights_only=True)["model"]
    right = torch.load(tmp_path / f"{b}.resume.pt", weights_only=True)["model"]
    assert all(torch.equal(left[key], right[key]) for key in left)


def test_interrupted_run_keeps_its_work_and_resumes_exactly(tmp_path):
    graph = small_graph()
    straight = train_policy_gradient(graph, config(max_instances=4),
                                     checkpoint_path=tmp_path / "a.pt", **quiet())
    with pytest.raises(KeyboardInterrupt):  # in the 2-opt of instance 3
        train_policy_gradient(graph, config(max_instances=4), improve=InterruptAt(3),
                              checkpoint_path=tmp_path / "b.pt", **quiet())
    kept = load_agnostic_model(ModelOptions(checkpoint=str(tmp_path / "b.pt")))
    assert kept.metadata.training["instances"] == 2
    assert kept.metadata.training["method"] == "policy_gradient"
    resumed = train_policy_gradient(graph, config(max_instances=4), resume=True,
                                    checkpoint_path=tmp_path / "b.pt", **quiet())
    assert resumed.resumed_from == 2 and resumed.instances == 4
    same_run(resumed, straight, tmp_path)
    with pytest.raises(ManeuverError, match="another training run"):
        train_policy_gradient(graph, config(max_instances=6, batch=4), resume=True,
                              checkpoint_path=tmp_path / "a.pt", **quiet())


def test_a_resumed_run_is_the_run_it_continues(tmp_path):
    graph = small_graph()
    straight = train_policy_gradient(graph, config(max_instances=4),
                                     checkpoint_path=tmp_path / "a.pt", **quiet())
    train_policy_gradient(graph, config(max_instances=2), checkpoint_path=tmp_path / "b.pt",
                          **quiet())
    resumed = train_policy_gradient(graph, config(max_instances=4), resume=True,
                                    checkpoint_path=tmp_path / "b.pt", **quiet())
    assert resumed.resumed_from == 2 and len(resumed.history) == 4
    same_run(resumed, straight, tmp_path)


def test_a_run_cut_inside_its_gradient_steps_finishes_them_when_resumed(tmp_path,
                                                                       monkeypatch):
    """An interruption during an instance's C_t steps saves the steps left; the
    resumed run does them first, then goes on as the straight run."""
    from maneuver.problems.itinerary.learning import policy_gradient

    settings = config(max_instances=3, hyperparameters={**TINY, "dropout": 0.2})
    # (dropout: the redone step must draw the same masks)
    graph = small_graph()
    straight = train_policy_gradient(graph, settings,
                                     checkpoint_path=tmp_path / "a.pt", **quiet())
    real, calls = policy_gradient.batch_loss, []

    def interrupted(*args, **kwargs):
        loss = real(*args, **kwargs)  # its batch and dropout masks drawn
        calls.append(1)
        if len(calls) == straight.history[0]["steps"] + 2:  # step 2 of instance 2
            raise KeyboardInterrupt
        return loss

    monkeypatch.setattr(policy_gradient, "batch_loss", interrupted)
    with pytest.raises(KeyboardInterrupt):
        train_policy_gradient(graph, settings,
                              checkpoint_path=tmp_path / "b.pt", **quiet())
    monkeypatch.setattr(policy_gradient, "batch_loss", real)
    payload = torch.load(tmp_path / "b.resume.pt", weights_only=True)
    assert payload["state"]["instances"] == 2 and payload["row"]["steps"] == 1
    assert payload["state"]["pending_steps"] == straight.history[1]["steps"] - 1
    resumed = train_policy_gradient(graph, settings, resume=True,
                                    checkpoint_path=tmp_path / "b.pt", **quiet())
    assert resumed.resumed_from == 2
    same_run(resumed, straight, tmp_path)


# -- the command -----------------------------------------------------------------------

@pytest.fixture(scope="module")
def host():
    return plugin_host_for_tests()


def command(host, *argv):
    args = build_parser(host).parse_args(["train", "itinerary", *argv])
    return args.handler(args, host)


def test_cli_checkpoint_loads_in_gcn_order(host, tmp_path, capsys):
    from maneuver.problems.itinerary.components.learned import GcnOptions, GcnOrder

    out = tmp_path / "pg.pt"
    code = command(host, "--method", "policy-gradient", "--generated-graphs", "1",
                   "--sizes", "16", "--graph-kind", "random", "--graph-p", "0.3",
                   "--pg-mandatory", "3-6", "--pg-instances", "3", "--pg-batch", "8",
                   "--pg-steps-per-node", "1", "--pg-save-every", "2", "--width", "8",
                   "--depth", "2", "--out", str(out), "--no-progress")
    text = capsys.readouterr().out
    assert code == 0 and "3 instances" in text and "instances per minute" in text
    model = load_agnostic_model(ModelOptions(checkpoint=str(out)))
    assert model.metadata.training["instances"] == 3
    graph = generators.random_connected_graph(16, 0.3, seed=0)  # the generated graph
    assert model.metadata.training["trained_on"] == graph.fingerprint()
    mission = generators.uniform_instances(graph, 1, 5, seed=9)[0]
    prepared = prepare(mission)
    proposal = GcnOrder(GcnOptions(), model).prepare(prepared).propose(Budget().start())
    assert sorted(proposal.order) == list(range(1, prepared.k + 1))
    code = command(host, "--method", "policy-gradient", "--generated-graphs", "1",
                   "--sizes", "16", "--graph-kind", "random", "--graph-p", "0.3",
                   "--pg-mandatory", "3-6", "--pg-instances", "4", "--pg-batch", "8",
                   "--pg-steps-per-node", "1", "--pg-save-every", "2", "--width", "8",
                   "--depth", "2", "--out", str(out), "--no-progress", "--resume")
    assert code == 0 and "resumed after 3" in capsys.readouterr().out


@pytest.mark.parametrize(("argv", "field"), [
    (["--pg-mandatory", "1-4"], "--pg-mandatory"),
    (["--pg-mandatory", "x"], "--pg-mandatory"),
    (["--pg-window", "0"], "--pg-window"),
    (["--pg-batch", "0"], "--pg-batch"),
    (["--pg-steps-per-node", "0"], "--pg-steps-per-node"),
    (["--pg-instances", "-2"], "--pg-instances"),
    (["--pg-save-every", "0"], "--pg-save-every"),
    (["--architecture", "per-graph"], "--architecture"),
    (["--head", "value"], "--head"),
    (["--generated-graphs", "2"], "--generated-graphs"),
    (["--sizes", "3000"], "--sizes"),
    (["--resume"], "--resume"),
])
def test_bad_policy_gradient_options_are_refused_in_one_line(host, tmp_path, argv, field):
    base = ["--method", "policy-gradient", "--generated-graphs", "1", "--sizes", "16",
            "--graph-kind", "random", "--pg-instances", "2", "--out", str(tmp_path / "m.pt")]
    with pytest.raises(ManeuverError) as caught:
        command(host, *base, *argv)
    assert field in str(caught.value) and "\n" not in str(caught.value)
    assert not (tmp_path / "m.pt").exists()


def test_a_budget_is_required(host, tmp_path):
    with pytest.raises(ManeuverError, match="needs a budget"):
        command(host, "--method", "policy-gradient", "--generated-graphs", "1", "--sizes",
                "16", "--out", str(tmp_path / "m.pt"))
