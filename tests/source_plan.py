"""Measures of the house plan read from the sources (docs/architecture.md,
"Rules the layers keep"): the import graph with imports inside functions counted,
its cycles, module and function lengths, files per problem folder, and which
modules are experiments.

Run ``python tests/source_plan.py`` for a report; ``tests/test_source_plan.py``
holds the targets.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[1]
ROOTS = {
    "maneuver": REPOSITORY / "framework",
    "maneuver.plugins": REPOSITORY / "plugins",
    "maneuver.problems": REPOSITORY / "problems",
}
#: The word that marks a data table allowed past the function-length rule.
DATA_TABLE_MARK = "data table"


@dataclass
class Module:
    name: str
    path: Path
    package: str
    tree: ast.Module
    lines: int
    imports: list[tuple[int, str]] = field(default_factory=list)


def _module_name(path: Path, root: Path, root_name: str) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join([root_name, *parts])


def read_modules() -> dict[str, Module]:
    """Every module of the three source folders, by its ``maneuver...`` name."""
    modules: dict[str, Module] = {}
    for root_name, root in ROOTS.items():
        for path in sorted(root.rglob("*.py")):
            if root_name == "maneuver" and any(
                path.is_relative_to(other) for other in list(ROOTS.values())[1:]
            ):
                continue
            name = _module_name(path, root, root_name)
            package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
            text = path.read_text(encoding="utf-8")
            tree = ast.parse(text, filename=str(path))
            modules[name] = Module(name, path, package, tree, len(text.splitlines()))
    for module in modules.values():
        module.imports = list(module_imports(module, modules))
    return modules


def module_imports(module: Module, modules: dict[str, Module]) -> Iterator[tuple[int, str]]:
    """``(line, module)`` for every import of a ``maneuver`` module, anywhere in
    the file: ``from pkg import name`` is an import of ``pkg.name`` when that is a
    module, else of ``pkg``."""
    for node in ast.walk(module.tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name in modules:
                    yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.package.split(".")
                base = base[: len(base) - node.level + 1]
                source = ".".join([*base, node.module] if node.module else base)
            else:
                source = node.module or ""
            for alias in node.names:
                target = f"{source}.{alias.name}"
                if target in modules:
                    yield node.lineno, target
                elif source in modules:
                    yield node.lineno, source


def import_cycles(modules: dict[str, Module]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    graph = {name: sorted({target for _, target in m.imports if target != name})
             for name, m in modules.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []
    counter = 0

    def visit(start: str) -> None:
        nonlocal counter
        work = [(start, iter(graph[start]))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(graph[child])))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    components.append(sorted(component))

    for name in graph:
        if name not in index:
            visit(name)
    return sorted(components)


def long_functions(modules: dict[str, Module], limit: int = 80) -> list[tuple[str, str, int]]:
    """``(module, function, lines)`` of every function longer than ``limit``
    lines, except those whose docstring names them a data table."""
    found = []
    for module in modules.values():
        for node in ast.walk(module.tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                length = node.end_lineno - node.lineno + 1
                doc = ast.get_docstring(node) or ""
                if length > limit and DATA_TABLE_MARK not in doc.lower():
                    found.append((module.name, node.name, length))
    return sorted(found, key=lambda item: -item[2])


def long_modules(modules: dict[str, Module], limit: int = 500) -> list[tuple[str, int]]:
    return sorted(((m.name, m.lines) for m in modules.values() if m.lines > limit),
                  key=lambda item: -item[1])


def files_per_problem_folder() -> dict[str, int]:
    """How many ``.py`` files sit directly in each problem's folder."""
    problems = ROOTS["maneuver.problems"]
    return {folder.name: len(list(folder.glob("*.py")))
            for folder in sorted(problems.iterdir())
            if folder.is_dir() and (folder / "__init__.py").exists()}


def is_experiment(name: str) -> bool:
    """Benchmarks, reports, thesis figures and trainer commands: the modules under
    a problem's ``experiments`` package."""
    return ".experiments" in name or name.endswith(".experiments")


def library_imports_of_experiments(modules: dict[str, Module]) -> list[tuple[str, int, str]]:
    """``(module, line, experiment module)`` for every import of an experiment
    module from outside the experiments (the CLIs' lazy command references are
    strings, not imports)."""
    return [(m.name, line, target) for m in modules.values() if not is_experiment(m.name)
            for line, target in m.imports if is_experiment(target)]


def report() -> str:
    modules = read_modules()
    lines = [f"{len(modules)} modules, {sum(m.lines for m in modules.values())} lines"]
    cycles = import_cycles(modules)
    lines.append(f"import cycles: {len(cycles)}")
    lines += [f"  {' <-> '.join(c)}" for c in cycles]
    lines.append(f"modules over 500 lines: {long_modules(modules)}")
    lines.append("functions over 80 lines:")
    lines += [f"  {m}.{f}: {n}" for m, f, n in long_functions(modules)]
    lines.append(f"files per problem folder: {files_per_problem_folder()}")
    lines.append(f"library imports of experiments: {library_imports_of_experiments(modules)}")
    return "\n".join(lines)


if __name__ == "__main__":
    print(report())
