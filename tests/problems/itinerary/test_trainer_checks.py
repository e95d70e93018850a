"""``maneuver train itinerary`` refuses what it cannot finish before any work: output
files it could not write, a thread count torch cannot start, and it shows progress on
stderr through every phase of a run."""

from __future__ import annotations

import json

import pytest

from maneuver.testing import needs_extra

torch = needs_extra("torch", "learn")

import maneuver.cli.main as cli  # noqa: E402
from maneuver.plugins.learning.trainer_checks import max_threads  # noqa: E402
from maneuver.problems.itinerary.experiments import trainer_cli  # noqa: E402
from maneuver.problems.itinerary.formats.graph_formats import graph_to_node_link  # noqa: E402
from maneuver.problems.itinerary.generators import random_connected_graph  # noqa: E402
from maneuver.testing import plugin_host_for_tests  # noqa: E402

pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def host():
    return plugin_host_for_tests()


@pytest.fixture
def run_cli(host, monkeypatch):
    monkeypatch.setattr(cli, "build_plugin_host", lambda **kw: host)
    return cli.main


@pytest.fixture
def graph_file(tmp_path):
    path = tmp_path / "g.json"
    path.write_text(json.dumps(graph_to_node_link(random_connected_graph(8, 0.4, seed=3))))
    return path


@pytest.fixture
def no_work(monkeypatch):
    """Any graph making or data generation fails the test: refusals come first."""
    def forbidden(*args, **kwargs):
        raise AssertionError("work started before the options were refused")

    monkeypatch.setattr(trainer_cli, "_graphs", forbidden)
    monkeypatch.setattr(trainer_cli, "_make_data", forbidden)


def refused(run_cli, capsys, argv):
    code = run_cli(["train", "itinerary", *argv])
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1, err
    return err


@pytest.mark.parametrize("where", ["under-a-file", "proc"])
def test_an_out_that_cannot_be_written_is_refused_before_any_work(
        run_cli, capsys, tmp_path, graph_file, no_work, where):
    blocker = tmp_path / "plain-file"
    blocker.write_text("x")
    out = blocker / "m.pt" if where == "under-a-file" else "/proc/nope/m.pt"
    err = refused(run_cli, capsys, ["--graph", str(graph_file), "--out", str(out),
                                    "--data-dir", str(tmp_path / "data")])
    assert "--out" in err
    assert not (tmp_path / "data").exists()


def test_a_data_dir_that_cannot_be_written_is_refused(run_cli, capsys, tmp_path,
                                                       graph_file, no_work):
    err = refused(run_cli, capsys, ["--graph", str(graph_file), "--out",
                                    str(tmp_path / "m.pt"), "--data-dir", "/proc/nope/d"])
    assert "--data-dir" in err and "/proc/nope/d" in err


def test_a_missing_resume_file_is_refused_before_any_work(run_cli, capsys, tmp_path,
                                                           graph_file, no_work):
    err = refused(run_cli, capsys, ["--graph", str(graph_file), "--out",
                                    str(tmp_path / "m.pt"), "--data-dir",
                                    str(tmp_path / "d"), "--resume"])
    assert "--resume" in err and "m.resume.pt" in err


@pytest.mark.parametrize("threads", ["0", "1000000"])
def test_threads_beyond_the_cap_are_refused(run_cli, capsys, tmp_path, graph_file, no_work,
                                            threads):
    err = refused(run_cli, capsys, ["--graph", str(graph_file), "--out",
                                    str(tmp_path / "m.pt"), "--threads", threads])
    assert "--threads" in err and str(max_threads()) in err


def test_every_phase_shows_progress_on_stderr(run_cli, capsys, tmp_path, graph_file):
    code = run_cli(["train", "itinerary", "--graph", str(graph_file), "--method",
                    "backwards-astar+teacher", "--astar-seconds", "0.3",
                    "--max-mandatory", "3", "--mandatory", "2-3", "--gamma", "1",
                    "--teacher-time-limit", "1", "--width", "8", "--depth", "1",
                    "--max-epochs", "2", "--out", str(tmp_path / "m.pt")])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    err = captured.err
    assert "backwards A* on" in err and "examples" in err   # the search's counts
    assert "teacher batches:" in err                          # the teacher's bar
    assert "training epoch 1/2:" in err and "loss" in err     # each epoch's batches
    assert "validation epoch 1/2:" in err                     # each evaluation
    assert "~" in err and "left]" in err                      # time left shown
