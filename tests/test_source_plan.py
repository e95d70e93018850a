"""The house plan, checked on the sources (docs/architecture.md, "Rules the layers
keep"): no import cycle (imports inside functions count), no long module or
function, few files directly in a problem's folder, experiments out of the library.

Where a rule is not met yet, the exceptions are listed here by name: a new one
fails, and so does a listed one that was fixed (so the list stays true and only
shrinks).
"""

from __future__ import annotations

import ast
import importlib.util
import sys
from pathlib import Path

import pytest


def _load_measures():
    """The measures live beside this file (``python tests/source_plan.py`` prints
    them); tests are imported in importlib mode, so the module is loaded by path."""
    spec = importlib.util.spec_from_file_location(
        "source_plan", Path(__file__).with_name("source_plan.py"))
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("source_plan", module)
    spec.loader.exec_module(module)
    return module


plan = _load_measures()
Module = plan.Module
files_per_problem_folder = plan.files_per_problem_folder
import_cycles = plan.import_cycles
is_experiment = plan.is_experiment
library_imports_of_experiments = plan.library_imports_of_experiments
long_functions = plan.long_functions
long_modules = plan.long_modules
module_imports = plan.module_imports
read_modules = plan.read_modules

#: Cycles left, each a sorted list of modules.
KNOWN_CYCLES: list[list[str]] = []
#: Modules over 500 lines left.
KNOWN_LONG_MODULES: set[str] = set()
#: Functions over 80 lines left, as ``module.function``.
KNOWN_LONG_FUNCTIONS: set[str] = set()
MAX_FILES_PER_PROBLEM_FOLDER = 12


@pytest.fixture(scope="module")
def modules():
    found = read_modules()
    assert len(found) > 150, "the sources were not found"
    return found


def _ratchet(found: set[str], known: set[str], what: str) -> None:
    new = sorted(found - known)
    fixed = sorted(known - found)
    assert not new, f"new {what}: {new}"
    assert not fixed, f"fixed, take them off the list in this test: {fixed}"


def test_no_import_cycle_beyond_the_known_ones(modules):
    cycles = import_cycles(modules)
    _ratchet({" <-> ".join(c) for c in cycles},
             {" <-> ".join(c) for c in KNOWN_CYCLES}, "import cycles")


def test_the_cycle_finder_sees_imports_inside_functions():
    """A cycle hidden by an import inside a function is still a cycle."""
    texts = {"pkg.a": "import pkg.b\n", "pkg.b": "def late():\n    from pkg import a\n",
             "pkg.c": "from pkg.a import name\n"}
    probe = {name: Module(name, Path(name), "pkg", ast.parse(text), 1)
             for name, text in texts.items()}
    for module in probe.values():
        module.imports = list(module_imports(module, probe))
    assert import_cycles(probe) == [["pkg.a", "pkg.b"]]


def test_no_module_over_500_lines_beyond_the_known_ones(modules):
    _ratchet({name for name, _ in long_modules(modules)}, KNOWN_LONG_MODULES,
             "modules over 500 lines")


def test_no_function_over_80_lines_beyond_the_known_ones(modules):
    _ratchet({f"{module}.{function}" for module, function, _ in long_functions(modules)},
             KNOWN_LONG_FUNCTIONS, "functions over 80 lines")


def test_few_files_directly_in_a_problem_folder():
    counts = files_per_problem_folder()
    assert set(counts) >= {"itinerary", "dtnu", "multicriteria"}
    crowded = {name: n for name, n in counts.items() if n > MAX_FILES_PER_PROBLEM_FOLDER}
    assert crowded == {}


def test_the_solving_library_never_imports_an_experiment(modules):
    experiments = [name for name in modules if is_experiment(name)]
    assert len(experiments) >= 10, "the experiments packages were not found"
    assert library_imports_of_experiments(modules) == []
