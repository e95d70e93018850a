"""Cells of the benchmark tables, written the way thesis Table 3.5 writes them."""

from __future__ import annotations


def format_count(value: float | None) -> str:
    """A count in three significant digits with K or M (``11.7K``, ``98.6M``), the
    thesis' notation for node visits; ``-`` where there is none."""
    if value is None:
        return "-"
    for unit, size in (("M", 1e6), ("K", 1e3)):
        if value >= size:
            return f"{value / size:.3g}{unit}"
    return f"{value:.3g}"
