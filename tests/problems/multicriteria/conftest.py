"""The plugin host of the multicriteria tests: the built-ins, found through their entry
points (group ``maneuver.builtins``), the multicriteria plugin among them."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import pytest

from maneuver.config import parse_stack_text
from maneuver.plugin_host import PluginHost
from maneuver.stack import Stack
from maneuver.testing import plugin_host_for_tests


@pytest.fixture(scope="session")
def mc_host() -> PluginHost:
    return plugin_host_for_tests()


@pytest.fixture(scope="session")
def mc_stack(mc_host: PluginHost) -> Callable[..., Stack]:
    """``mc_stack(solver, **options)``: a multicriteria stack of that solver, its options
    in ``[solver]``, on the tests' plugin host."""
    def build(solver: str, **options: Any) -> Stack:
        lines = ['problem = "multicriteria"', "[solver]", f'name = "{solver}"']
        lines += [f"{key} = {json.dumps(value)}" for key, value in options.items()]
        return Stack(parse_stack_text("\n".join(lines) + "\n", "test stack"), mc_host)

    return build


@pytest.fixture
def run_cli(mc_host: PluginHost, monkeypatch: pytest.MonkeyPatch) -> Callable[..., int]:
    """``maneuver``'s ``main`` on the test plugin host (in process)."""
    import maneuver.cli.main as cli

    monkeypatch.setattr(cli, "build_plugin_host", lambda **kw: mc_host)
    return cli.main
