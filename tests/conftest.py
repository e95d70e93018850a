"""Shared fixtures: a plugin host with entry-point autoload off; one torch thread for
the modules that train tiny networks."""

from __future__ import annotations

import pytest

from maneuver.plugin_host import PluginHost
from maneuver.testing import plugin_host_for_tests


@pytest.fixture(scope="session")
def pm() -> PluginHost:
    """Built-in plugins only; third-party entry points are not loaded."""
    return plugin_host_for_tests()


@pytest.fixture
def one_torch_thread():
    """Tiny networks: intra-op threads only contend (on a shared 2-core machine a
    training step took 100x longer with 2 threads than with 1).  Modules that train
    use it with ``pytestmark = pytest.mark.usefixtures("one_torch_thread")``."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
