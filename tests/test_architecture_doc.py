"""docs/architecture.md is drawn from the code: its table of core modules, its
skeleton of each problem and its deprecated names stay equal to the sources."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

import maneuver
import maneuver.problems

PAGE = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"
FRAMEWORK = Path(maneuver.__file__).parent
PROBLEMS = Path(maneuver.problems.__file__).parent


def _section(title: str) -> str:
    text = PAGE.read_text(encoding="utf-8")
    start = text.index(f"## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start: end if end != -1 else len(text)]


def _table_rows(section: str) -> list[list[str]]:
    rows = [line for line in section.splitlines() if line.startswith("| ")]
    return [[cell.strip() for cell in row.strip("|").split("|")] for row in rows[1:]
            if not set(row) <= set("|- ")]


def _top_entries(folder: Path) -> set[str]:
    """Modules and packages directly in ``folder`` (``__init__`` left out)."""
    names = {path.stem for path in folder.glob("*.py") if path.stem != "__init__"}
    names |= {path.name for path in folder.iterdir()
              if path.is_dir() and (path / "__init__.py").exists()}
    return names


def test_the_core_table_names_every_framework_module():
    rows = _table_rows(_section("Modules of the core"))
    documented = {name.removeprefix("maneuver.")
                  for row in rows for name in re.findall(r"`(maneuver\.[a-z_]+)`", row[0])}
    assert documented == _top_entries(FRAMEWORK) - {"plugins", "problems"}


@pytest.mark.parametrize("problem", ["itinerary", "dtnu", "multicriteria"])
def test_the_skeleton_table_holds_every_room_of_each_problem(problem):
    rows = _table_rows(_section("One skeleton per problem"))
    header = next(line for line in _section("One skeleton per problem").splitlines()
              if line.startswith("| room"))
    column = [cell.strip() for cell in header.strip("|").split("|")].index(problem)
    documented = {name.rstrip("/").removesuffix(".py").split(".")[0]
                  for row in rows for name in re.findall(r"`([a-z_./]+)`", row[column])}
    # the names of the problem's own column only (not the itinerary's formats, say)
    assert documented == _top_entries(PROBLEMS / problem) | {
        name for name in ("stacks", "examples") if (PROBLEMS / problem / name).is_dir()}


def test_the_deprecated_names_are_the_installed_aliases():
    rows = _table_rows(_section("Deprecated module names"))
    documented = {row[0].strip("`"): tuple(re.findall(r"`([\w.]+)`", row[1])) for row in rows}
    installed = {}
    for problem in ("itinerary", "dtnu", "multicriteria"):
        moved = importlib.import_module(f"maneuver.problems.{problem}").MOVED_MODULES
        installed.update({old: (new,) if isinstance(new, str) else tuple(new)
                          for old, new in moved.items()})
    assert documented == installed
