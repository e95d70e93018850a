"""Batches into CSV: rows kept on resume, every new row written as it finishes."""

from __future__ import annotations

from maneuver.batch import read_rows, run_into_csv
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
