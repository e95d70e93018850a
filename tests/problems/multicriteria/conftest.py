"""The plugin host of the multicriteria tests: the built-ins, found through their entry
points (group ``maneuver.builtins``), the multicriteria plugin among them."""

from __future__ import annotations

import pytest

from maneuver.plugin_host import PluginHost
from maneuver.testing import plugin_host_for_tests


@pytest.fixture(scope="session")
def mc_host() -> PluginHost:
    return plugin_host_for_tests()
