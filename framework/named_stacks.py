"""The stacks shipped inside the problems' packages, found by name
(``maneuver solve --stack itinerary/dp``; ARCHITECTURE.md, "Stacks are chosen by
configuration").

The TOML files are read once per plugin host: every lookup of a name, the
``maneuver stacks`` listing and the problem aliases share that one reading.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

from maneuver.config import StackConfig, load_stack_file, parse_stack_text
from maneuver.errors import UnknownComponentError
from maneuver.plugin_host import PluginHost
from maneuver.registry import suggest


def named_stacks(host: PluginHost) -> dict[str, tuple[str, str]]:
    """Every shipped stack: ``name -> (problem, TOML text)`` (a copy: read once per
    host, see the module docstring)."""
    if "named stacks" not in host.memo:
        host.memo["named stacks"] = _read_named_stacks(host)
    return dict(host.memo["named stacks"])


def _read_named_stacks(host: PluginHost) -> dict[str, tuple[str, str]]:
    stacks: dict[str, tuple[str, str]] = {}
    for entry in host.registry.entries("problem"):
        spec = entry.spec
        package = getattr(spec, "stacks_package", None)
        if not package:
            continue
        folder = importlib.resources.files(package)
        for item in sorted(folder.iterdir(), key=lambda p: p.name):
            if not item.name.endswith(".toml"):
                continue
            stem = item.name[: -len(".toml")]
            text = item.read_text(encoding="utf-8")
            stacks[f"{spec.name}/{stem}"] = (spec.name, text)
            if stem == getattr(spec, "default_stack", "default"):
                stacks[spec.name] = (spec.name, text)
    return stacks


def stack_aliases(host: PluginHost) -> dict[str, str]:
    """``alias -> stack`` of the shipped stacks that are another stack under a second
    name: a problem's name stands for its default stack (``itinerary`` is
    ``itinerary/default``, ``dtnu`` is ``dtnu/ts``)."""
    aliases: dict[str, str] = {}
    for entry in host.registry.entries("problem"):
        spec = entry.spec
        if not getattr(spec, "stacks_package", None):
            continue
        target = f"{spec.name}/{getattr(spec, 'default_stack', 'default')}"
        aliases[spec.name] = target
    stacks = named_stacks(host)
    return {alias: target for alias, target in aliases.items()
            if alias in stacks and target in stacks}


def resolve_stack(name_or_path: str | Path, host: PluginHost) -> StackConfig:
    """A stack by shipped name (``itinerary/dp``, ``itinerary``) or by file path."""
    text = str(name_or_path)
    path = Path(text)
    if text.endswith(".toml") or path.is_file():
        return load_stack_file(path)
    stacks = named_stacks(host)
    if text in stacks:
        _, toml_text = stacks[text]
        return parse_stack_text(toml_text, f"stack {text}")
    known = sorted(stacks)
    raise UnknownComponentError("stack", text, known, suggestion=suggest(text, known))
