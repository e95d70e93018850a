"""Shared fixtures: a plugin host with entry-point autoload off."""

from __future__ import annotations

import pytest

from maneuver.plugin_host import PluginHost
from maneuver.testing import plugin_host_for_tests


@pytest.fixture(scope="session")
def pm() -> PluginHost:
    """Built-in plugins only; third-party entry points are not loaded."""
    return plugin_host_for_tests()
