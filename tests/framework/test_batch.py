"""Batches into CSV: rows kept on resume, every new row written as it finishes."""

from __future__ import annotations

import pytest

from maneuver.batch import check_batch_arguments, check_positive, read_rows, run_into_csv
from maneuver.errors import ConfigError, InputError
from maneuver.plugins.executors.local import LocalExecutor, LocalExecutorConfig


def row_of(number: int) -> dict[str, int]:
    return {"job": number, "square": number * number}


def test_rows_are_written_and_previous_rows_kept(tmp_path):
    path = tmp_path / "out.csv"
    executor = LocalExecutor(LocalExecutorConfig(workers=1, progress=False))
    first = run_into_csv(executor, row_of, [1, 2], path, ("job", "square"))
    assert [r["square"] for r in first] == [1, 4]
    previous = read_rows(path)
    assert previous == [{"job": "1", "square": "1"}, {"job": "2", "square": "4"}]
    both = run_into_csv(executor, row_of, [3], path, ("job", "square"), previous=previous)
    assert len(both) == 3
    assert [r["job"] for r in read_rows(path)] == ["1", "2", "3"]
    assert read_rows(tmp_path / "absent.csv") == []


FIELDS = ("job", "square")


def test_a_torn_last_row_is_dropped_and_reported(tmp_path, capsys):
    path = tmp_path / "out.csv"
    path.write_text("job,square\r\n1,1\r\n2,4\r\n3,")  # cut while writing row 3
    assert read_rows(path, FIELDS) == [{"job": "1", "square": "1"}, {"job": "2", "square": "4"}]
    warning = capsys.readouterr().err.strip()
    assert warning == f"maneuver: warning: dropped a torn last row of {path}"
    path.write_text("job,square\r\n1,1\r\n2,4\r\n3,9")  # all fields, but no line break
    assert len(read_rows(path, FIELDS)) == 2
    path.write_text("job,square\r\n1,1\r\n2\r\n")  # a short last row
    assert read_rows(path, FIELDS) == [{"job": "1", "square": "1"}]
    path.write_text("job,sq")  # only part of the header
    assert read_rows(path, FIELDS) == []
    assert "torn header" in capsys.readouterr().err
    path.write_text("")
    assert read_rows(path, FIELDS) == []


def test_complete_rows_are_kept_without_a_warning(tmp_path, capsys):
    path = tmp_path / "out.csv"
    path.write_text("job,square\r\n1,1\r\n2,4\r\n")
    assert len(read_rows(path, FIELDS)) == 2
    assert capsys.readouterr().err == ""


def test_a_foreign_csv_is_refused_naming_the_file_and_columns(tmp_path):
    path = tmp_path / "out.csv"
    path.write_text("benchmark,job\nB1,1\n")
    with pytest.raises(InputError, match=r"out\.csv: .*missing columns square; "
                                         r"unexpected columns benchmark"):
        read_rows(path, FIELDS)
    path.write_text("job\n1\n")
    assert read_rows(path, FIELDS, optional=("square",)) == [{"job": "1"}]


def test_a_damaged_middle_row_or_unreadable_key_is_refused(tmp_path):
    path = tmp_path / "out.csv"
    path.write_text("job,square\n1\n2,4\n")
    with pytest.raises(InputError, match="row 2 has 1 fields"):
        read_rows(path, FIELDS)
    path.write_text("job,square\nx,1\n2,4\n")
    with pytest.raises(InputError, match=r"row 2 cannot be read"):
        read_rows(path, FIELDS, key=lambda row: int(row["job"]))


def test_batch_arguments_are_checked(tmp_path):
    import argparse

    check_batch_arguments(argparse.Namespace(workers=1, out=tmp_path / "new" / "folder"))
    with pytest.raises(ConfigError, match="--workers"):
        check_batch_arguments(argparse.Namespace(workers=0, out=tmp_path))
    (tmp_path / "file").write_text("")
    with pytest.raises(ConfigError, match=r"--out.*is a file"):
        check_batch_arguments(argparse.Namespace(workers=None, out=tmp_path / "file" / "x"))
    with pytest.raises(ConfigError, match="--time-limit"):
        check_positive(-1.0, "--time-limit")
    check_positive(None, "--sample", integer=True)


def test_a_csv_that_is_not_utf8_is_refused_naming_the_file(tmp_path):
    path = tmp_path / "rows.csv"
    path.write_bytes(b"name,value\nok,1\n\xff\xfebad,2\n")
    with pytest.raises(InputError, match=r"rows\.csv: not a UTF-8 CSV file \(byte 16"):
        read_rows(path, ["name", "value"])


def test_a_non_utf8_csv_under_resume_is_one_line_in_the_cli(tmp_path, capsys):
    from maneuver.cli.main import main

    out = tmp_path / "bench"
    out.mkdir()
    (out / "itinerary.csv").write_bytes(b"\xff\xfe\x00garbage\n")
    code = main(["bench", "itinerary", "--out", str(out), "--resume", "--tables", "A",
                 "--per-size", "1", "--workers", "1"])
    assert code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "not a UTF-8 CSV file" in lines[0]


def test_duplicated_rows_are_dropped_on_resume_with_a_warning(tmp_path, capsys):
    path = tmp_path / "out.csv"
    path.write_text("job,square\r\n1,1\r\n2,4\r\n1,1\r\n2,5\r\n3,9\r\n")
    rows = read_rows(path, FIELDS, key=lambda row: int(row["job"]))
    assert [(r["job"], r["square"]) for r in rows] == [("1", "1"), ("2", "4"), ("3", "9")]
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "dropped 2 duplicated row(s)" in err
    executor = LocalExecutor(LocalExecutorConfig(workers=1, progress=False))
    run_into_csv(executor, row_of, [4], path, FIELDS, previous=rows)
    assert [r["job"] for r in read_rows(path, FIELDS)] == ["1", "2", "3", "4"]


def test_bench_itinerary_resume_measures_each_job_once(tmp_path, capsys):
    from maneuver.cli.main import main

    out = tmp_path / "bench"
    argv = ["bench", "itinerary", "--out", str(out), "--tables", "A", "--per-size", "1",
            "--workers", "1", "--stacks", "itinerary/dp"]
    assert main(argv) == 0
    csv_path = out / "itinerary.csv"
    lines = csv_path.read_text().splitlines(keepends=True)
    csv_path.write_text("".join([*lines, *lines[1:]]))  # every row twice
    capsys.readouterr()
    assert main([*argv, "--resume"]) == 0
    assert "duplicated row(s)" in capsys.readouterr().err
    assert csv_path.read_text().splitlines(keepends=True) == lines
