"""Shared checks of the map reader tests."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path

import pytest

from maneuver.problems.itinerary.maps import read_map


def _refusal(path: Path, weight: str | None = None) -> str:
    """The message of the InputError that reading ``path`` raises."""
    from maneuver.errors import InputError

    with pytest.raises(InputError) as info:
        read_map(path, weight=weight)
    return str(info.value)


def _assert_refused(path: Path, weight: str | None, fragments: Iterable[str]) -> None:
    """Reading ``path`` is an InputError on one line naming the file and each
    fragment (the field, the value)."""
    message = _refusal(path, weight)
    assert str(path) in message and "\n" not in message
    for fragment in fragments:
        assert fragment in message


@pytest.fixture
def refusal() -> Callable[..., str]:
    """``refusal(path, weight=None)``: reading the map is an InputError; its message."""
    return _refusal


@pytest.fixture
def assert_refused():
    """:func:`_assert_refused`, for the tests of each format."""
    return _assert_refused
