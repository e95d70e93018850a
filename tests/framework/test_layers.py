"""The layers keep their rules (docs/architecture.md, "Rules the layers keep"):

- ``maneuver`` (framework/) imports nothing from ``maneuver.plugins`` or
  ``maneuver.problems``;
- ``maneuver.plugins`` never imports a problem;
- a problem imports another problem only if its ``ProblemSpec.depends_on`` names it,
  and then only the modules that problem lists in ``public_modules``.

Checked on the source text (every ``import`` statement, including those inside
functions), so a lazy import cannot hide a dependency.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

import maneuver
import maneuver.plugins
import maneuver.problems
from maneuver.specs import ProblemSpec

FRAMEWORK = Path(maneuver.__file__).parent
PLUGINS = Path(maneuver.plugins.__file__).parent
PROBLEMS = Path(maneuver.problems.__file__).parent


def imported_modules(path: Path, package: str) -> Iterator[tuple[int, str]]:
    """``(line, absolute module name)`` of every import in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                module = ".".join([*base, node.module] if node.module else base)
            else:
                module = node.module or ""
            for alias in node.names:  # `from a.b import c`: a.b.c (c a module or a name)
                yield node.lineno, f"{module}.{alias.name}"


def module_name(path: Path, root: Path, root_name: str) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join([root_name, *parts])


def source_files(root: Path, root_name: str, skip: tuple[Path, ...] = ()):
    for path in sorted(root.rglob("*.py")):
        if any(path.is_relative_to(other) for other in skip):
            continue
        name = module_name(path, root, root_name)
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        yield path, name, package


def test_the_framework_imports_no_plugin_and_no_problem():
    checked = 0
    for path, _name, package in source_files(FRAMEWORK, "maneuver"):
        if path.is_relative_to(PLUGINS) or path.is_relative_to(PROBLEMS):
            continue
        for line, module in imported_modules(path, package):
            checked += 1
            assert not module.startswith(("maneuver.plugins", "maneuver.problems")), \
                f"{path.name}:{line} imports {module}"
    assert checked > 50


def test_plugins_import_no_problem():
    checked = 0
    for path, _name, package in source_files(PLUGINS, "maneuver.plugins"):
        for line, module in imported_modules(path, package):
            checked += 1
            assert not module.startswith("maneuver.problems"), \
                f"{path.relative_to(PLUGINS)}:{line} imports {module}"
    assert checked > 20


def problem_specs(pm) -> dict[str, ProblemSpec]:
    return {entry.spec.name: entry.spec for entry in pm.registry.entries("problem")}


def cross_problem_imports(path: Path, package: str, owner: str,
                          specs: dict[str, ProblemSpec]) -> Iterator[tuple[str, str | None]]:
    """``(import, None)`` for each allowed import of another problem in ``path``, or
    ``(import, why not)`` for a forbidden one."""
    spec = specs[owner]
    for line, module in imported_modules(path, package):
        parts = module.split(".")
        if parts[:2] != ["maneuver", "problems"] or len(parts) < 3 or parts[2] == owner:
            continue
        other = parts[2]
        where = f"{path.name}:{line} imports {module}"
        if other not in spec.depends_on:
            yield where, f"problem {owner!r} does not declare depends_on={other!r}"
            continue
        public = [f"maneuver.problems.{other}.{m}" for m in specs[other].public_modules]
        if not any(module == m or module.startswith(m + ".") for m in public):
            yield where, f"not a public module of {other!r}"
            continue
        yield where, None


def test_problems_import_only_the_public_modules_of_problems_they_depend_on(pm):
    specs = problem_specs(pm)
    packages = {path.name for path in PROBLEMS.iterdir() if (path / "__init__.py").exists()}
    assert {"itinerary", "dtnu"} <= packages <= set(specs)
    files = 0
    for path, _name, package in source_files(PROBLEMS, "maneuver.problems"):
        if path.parent == PROBLEMS:
            continue
        files += 1
        owner = path.relative_to(PROBLEMS).parts[0]
        for where, why_not in cross_problem_imports(path, package, owner, specs):
            assert why_not is None, f"{where}: {why_not}"
    assert files > 50


def test_declared_dependencies_and_public_modules_exist(pm):
    specs = problem_specs(pm)
    for spec in specs.values():
        for other in spec.depends_on:
            assert other in specs, f"{spec.name} depends on unknown problem {other!r}"
        for module in spec.public_modules:
            path = PROBLEMS / spec.name / Path(*module.split("."))
            assert path.with_suffix(".py").exists() or (path / "__init__.py").exists(), \
                f"{spec.name} lists missing public module {module!r}"
    assert specs["itinerary"].public_modules


@pytest.mark.parametrize(("source", "allowed"), [
    ("from maneuver.problems.itinerary.model import Graph\n", True),
    ("from maneuver.problems.itinerary.solvers import flow\n", True),
    ("from maneuver.problems.itinerary.cli import demo\n", False),
    ("import maneuver.problems.dtnu.model\n", False),
])
def test_the_rule_catches_a_forbidden_import(pm, tmp_path, source, allowed):
    """The checker on a would-be problem ``mine`` that builds on the itinerary."""
    specs = dict(problem_specs(pm))
    specs["mine"] = ProblemSpec(name="mine", depends_on=("itinerary",))
    path = tmp_path / "mine.py"
    path.write_text(source)
    found = list(cross_problem_imports(path, "maneuver.problems.mine", "mine", specs))
    assert found
    assert all(why_not is None for _, why_not in found) is allowed
