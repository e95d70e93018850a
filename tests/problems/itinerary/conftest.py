"""Fixtures shared by the itinerary tests."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from maneuver.problems.itinerary.paths.shortest_paths import clear_memory_cache
from maneuver.problems.itinerary.paths.terminal_paths import clear_row_cache


@pytest.fixture
def fresh_path_caches() -> Iterator[None]:
    """Empty shortest-path caches (all-pairs tables and memoized rows) around a test,
    so that what it measures or compares was computed by the test itself."""
    clear_memory_cache()
    clear_row_cache()
    yield
    clear_memory_cache()
    clear_row_cache()
