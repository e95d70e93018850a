"""Output locations are created and proven writable before any work starts."""

from __future__ import annotations

import pytest

from maneuver.errors import ConfigError
from maneuver.outputs import prepare_output_file, prepare_output_folder


def test_a_missing_folder_is_created_and_left_empty(tmp_path):
    folder = tmp_path / "a" / "b"
    assert prepare_output_folder(folder, field="--out") == folder
    assert folder.is_dir() and list(folder.iterdir()) == []


def test_a_folder_under_a_file_is_refused_naming_the_option(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ConfigError, match=r"--out.*is a file, not a folder"):
        prepare_output_folder(blocker / "sub", field="--out")
    with pytest.raises(ConfigError, match="is a file, not a folder"):
        prepare_output_file(blocker / "sub" / "model.pt", field="--out")


def test_a_place_that_cannot_be_created_is_refused():
    with pytest.raises(ConfigError, match=r"--out.*cannot create the folder /proc/nope"):
        prepare_output_file("/proc/nope/x.pt", field="--out")


def test_a_file_path_that_is_a_folder_or_must_not_be_replaced(tmp_path):
    with pytest.raises(ConfigError, match="is a folder, not a file"):
        prepare_output_file(tmp_path, field="--out")
    target = tmp_path / "report.csv"
    target.write_text("kept")
    assert prepare_output_file(target, field="--out") == target
    with pytest.raises(ConfigError, match="exists already"):
        prepare_output_file(target, field="--out", replace=False)
    assert target.read_text() == "kept"


def test_a_check_that_keeps_nothing_removes_the_folders_it_made(tmp_path):
    folder = tmp_path / "a" / "b"
    prepare_output_folder(folder, field="--out", keep=False)
    assert not (tmp_path / "a").exists()
    prepare_output_file(folder / "x.csv", field="--out", keep=False)
    assert list(tmp_path.iterdir()) == []
