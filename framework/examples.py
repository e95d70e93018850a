"""The example files the problems ship inside the package, reachable from anywhere.

A user's clone or wheel has no repository tree around it, so ``maneuver solve
problems/dtnu/examples/...`` works only from a checkout.  Every problem that ships
examples names the folder (``ProblemSpec.examples_package`` and
``examples_folder``); ``maneuver examples`` lists them, copies them, and
``maneuver solve --example NAME`` solves one where it is installed.

An example's name is ``<problem>/<path inside the folder>``
(``itinerary/crisis-22.json``, ``itinerary/maps/west-oakland.graphml``); the
suffix may be left out where the rest names one file (``dtnu/cimatti-figure-6-2``).
Text files that describe a folder (``README*``, ``ATTRIBUTION*``, ``LICENSE*``:
sources and licences of third-party data) are not examples of their own but are
copied beside every example of their folder.
"""

from __future__ import annotations

import importlib.resources
import shutil
from pathlib import Path
from typing import Any

from maneuver.errors import ManeuverError
from maneuver.registry import suggest

#: Files that document a folder of examples rather than being one.
NOTE_PREFIXES = ("readme", "attribution", "license", "licence", "notice")


def _is_note(path: Path) -> bool:
    return path.name.lower().startswith(NOTE_PREFIXES)


def _example_root(spec: Any) -> Path | None:
    package = getattr(spec, "examples_package", None)
    if not package:
        return None
    folder = getattr(spec, "examples_folder", "examples")
    root = Path(str(importlib.resources.files(package) / folder))
    return root if root.is_dir() else None


def shipped_examples(host: Any) -> dict[str, Path]:
    """Every shipped example: ``name -> installed path``, in name order."""
    examples: dict[str, Path] = {}
    for entry in host.registry.entries("problem"):
        root = _example_root(entry.spec)
        if root is None:
            continue
        for path in sorted(root.rglob("*")):
            if not path.is_file() or path.suffix in (".py", ".pyc") or _is_note(path):
                continue
            if "__pycache__" in path.parts:
                continue
            examples[f"{entry.spec.name}/{path.relative_to(root).as_posix()}"] = path
    return examples


def find_example(name: str, host: Any) -> Path:
    """The installed path of the example ``name`` (suffix optional), or one line
    naming the known examples and the closest one."""
    examples = shipped_examples(host)
    if name in examples:
        return examples[name]
    without_suffix = {}
    for full, path in examples.items():
        without_suffix.setdefault(full.rsplit(".", 1)[0], []).append(path)
    matches = without_suffix.get(name, [])
    if len(matches) == 1:
        return matches[0]
    if len(matches) > 1:
        names = sorted(full for full, path in examples.items() if path in matches)
        raise ManeuverError(f"--example {name!r} names several files ({', '.join(names)}); "
                            "give the suffix")
    close = suggest(name, sorted(examples) + sorted(without_suffix))
    hint = f" did you mean {close!r}?" if close else ""
    raise ManeuverError(f"--example: no shipped example {name!r};{hint} "
                        "see 'maneuver examples'")


def folder_notes(path: Path) -> list[Path]:
    """The notes (sources, licences) of the folder an example lies in."""
    return sorted(p for p in path.parent.iterdir() if p.is_file() and _is_note(p))


def copy_examples(names: list[str], destination: Path, host: Any) -> list[Path]:
    """Copy the named examples (every one when ``names`` is empty) into
    ``destination``, keeping their folders, each with its folder's notes; the
    files written, in order.  An existing file is never overwritten."""
    examples = shipped_examples(host)
    chosen = [find_example(name, host) for name in names] if names else list(examples.values())
    roots = {path: _root_of(path, host) for path in chosen}
    sources: list[tuple[Path, Path]] = []
    for path in chosen:
        problem, root = roots[path]
        for source in [path, *folder_notes(path)]:
            target = destination / problem / source.relative_to(root)
            if (source, target) not in sources:
                sources.append((source, target))
    clashes = [str(target) for _, target in sources if target.exists()]
    if clashes:
        raise ManeuverError(f"--to: {clashes[0]} exists; examples are never overwritten "
                            "(choose another folder)")
    try:
        for source, target in sources:
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source, target)
    except OSError as error:
        raise ManeuverError(f"--to {destination}: cannot write there "
                            f"({error.strerror or error})") from None
    return [target for _, target in sources]


def _root_of(path: Path, host: Any) -> tuple[str, Path]:
    for entry in host.registry.entries("problem"):
        root = _example_root(entry.spec)
        if root is not None and path.is_relative_to(root):
            return entry.spec.name, root
    raise ManeuverError(f"{path}: not a shipped example")  # unreachable for found names
