"""Shared fixtures of the framework tests: plugin modules made on the spot, and a host
with a backend whose dependency is not installed."""

from __future__ import annotations

import types
from collections.abc import Callable
from typing import Any

import pytest

import maneuver
from maneuver.plugin_host import PluginHost, build_plugin_host
from maneuver.specs import BackendSpec


def _plugin_module(name: str, *functions: Callable[..., Any],
                   **hooks: Callable[..., Any]) -> types.ModuleType:
    module = types.ModuleType(name)
    for function in functions:
        setattr(module, function.__name__, maneuver.hookimpl(function))
    for hook, function in hooks.items():
        setattr(module, hook, maneuver.hookimpl(function, specname=hook))
    return module


@pytest.fixture
def plugin_module() -> Callable[..., types.ModuleType]:
    """``plugin_module(name, *functions, **hooks)``: a module ``name`` holding hook
    implementations: each function under its own name, each keyword's function under
    the hook it names."""
    return _plugin_module


@pytest.fixture
def needy_host() -> PluginHost:
    """A host of plugin ``needy`` alone: its backend ``needy`` needs a module that is
    not installed (the ``sat`` extra)."""
    module = _plugin_module("needy", maneuver_register_backends=lambda: [
        BackendSpec(name="needy", factory=lambda c: None,
                    requires=("definitely_not_a_module_xyz",), extra="sat")])
    return build_plugin_host(autoload=False, extra_plugins=[("needy", module)])
