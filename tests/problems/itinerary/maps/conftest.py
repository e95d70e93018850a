"""Shared checks of the map reader tests."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import pytest

from maneuver.problems.itinerary.maps import read_map


def _assert_refused(path: Path, weight: str | None, fragments: Iterable[str]) -> None:
    """Reading ``path`` is an InputError on one line naming the file and each
    fragment (the field, the value)."""
    from maneuver.errors import InputError

    with pytest.raises(InputError) as info:
        read_map(path, weight=weight)
    message = str(info.value)
    assert str(path) in message and "\n" not in message
    for fragment in fragments:
        assert fragment in message


@pytest.fixture
def assert_refused():
    """:func:`_assert_refused`, for the tests of each format."""
    return _assert_refused
