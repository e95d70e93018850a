"""What the DTNU plugin declares: its statuses, the solver's backend needs, child orders."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest

from maneuver.budget import Budget
from maneuver.errors import ConfigError
from maneuver.plugin_host import PluginHost
from maneuver.plugins.backends.temporal import time_values
from maneuver.problems.dtnu import instance_checks, plugin
from maneuver.problems.dtnu.components import solver
from maneuver.problems.dtnu.formats import cimatti_format, json_format, thesis_format
from maneuver.problems.dtnu.formats.io import EXAMPLES, read_dtnu
from maneuver.problems.dtnu.solvers.ordering import (
    ChildOrder,
    CreationOrder,
    NodeOrder,
    ProgressFirstOrder,
)
from maneuver.problems.dtnu.solvers.state import compile_dtnu
from maneuver.problems.dtnu.status import STATUSES, DtnuStatus
from maneuver.stack import SolverComponents, load_stack


def test_the_problem_declares_its_own_statuses() -> None:
    (spec,) = plugin.maneuver_register_problems()
    assert spec.statuses == ("controllable", "not_controllable", "unknown") == STATUSES
    assert DtnuStatus.CONTROLLABLE == "controllable"  # a StrEnum: a plain str in JSON


def test_the_solver_declares_its_backend_and_imports_none() -> None:
    (spec,) = plugin.maneuver_register_solvers()
    assert spec.backend_capabilities == ("dtn",) and spec.default_backend == "dtn_auto"
    imported = {node.module for node in ast.walk(ast.parse(inspect.getsource(solver)))
                if isinstance(node, ast.ImportFrom)}
    assert not any(module and module.startswith("maneuver.plugins") for module in imported)
    with pytest.raises(ConfigError, match="'dtn' capability"):
        solver.TreeSearchSolver(solver.TreeSearchOptions(), SolverComponents())


@pytest.mark.parametrize(("stack", "backend"), [("dtnu/ts", "dtn_auto"),
                                                ("dtnu/ts-plain", "dtn_milp")])
def test_shipped_stacks_get_a_dtn_backend(pm: PluginHost, stack: str, backend: str) -> None:
    result = load_stack(stack, host=pm).solve(read_dtnu(EXAMPLES / "cimatti-figure-6-2.json"),
                                              Budget(time_limit=30))
    assert result.status == DtnuStatus.CONTROLLABLE
    assert result.stats["leaf_backend"] == backend


def test_a_stack_without_backend_gets_the_default_and_refuses_a_milp_one(
        pm: PluginHost, tmp_path: Path) -> None:
    bare = tmp_path / "bare.toml"
    bare.write_text('problem = "dtnu"\n[solver]\nname = "rtdc"\n', encoding="utf-8")
    result = load_stack(bare, host=pm).solve(read_dtnu(EXAMPLES / "cimatti-figure-6-2.json"),
                                             Budget(time_limit=30))
    assert result.status == DtnuStatus.CONTROLLABLE
    assert result.stats["leaf_backend"] == "dtn_auto"
    milp = tmp_path / "milp.toml"
    milp.write_text('problem = "dtnu"\n[solver]\nname = "rtdc"\n[backend]\nname = "highs"\n',
                    encoding="utf-8")
    with pytest.raises(ConfigError, match="dtn_auto") as caught:
        load_stack(milp, host=pm)
    assert "highs" in str(caught.value) and "milp.toml" in str(caught.value)


def test_two_child_orders_are_refused_not_ignored(pm: PluginHost, tmp_path: Path) -> None:
    path = tmp_path / "two.toml"
    path.write_text('problem = "dtnu"\n[solver]\nname = "rtdc"\n[child_order]\n'
                    'name = "progress_first"\n[[heuristics]]\nname = "creation_order"\n',
                    encoding="utf-8")
    with pytest.raises(ConfigError, match="one child order"):
        load_stack(path, host=pm)
    path.write_text('problem = "dtnu"\n[solver]\nname = "rtdc"\n[child_order]\n'
                    'name = "progress_first"\n[child_order]\nname = "creation_order"\n',
                    encoding="utf-8")
    with pytest.raises(ConfigError):
        load_stack(path, host=pm)


def test_a_child_order_under_heuristics_still_works_with_a_warning(pm: PluginHost,
                                                                     tmp_path: Path) -> None:
    """Stack files of the previous release named the child order in [[heuristics]]."""
    path = tmp_path / "old.toml"
    path.write_text('problem = "dtnu"\n[solver]\nname = "rtdc"\n[[heuristics]]\n'
                    'name = "creation_order"\n', encoding="utf-8")
    with pytest.warns(DeprecationWarning, match=r"in a \[child_order\] table"):
        old = load_stack(path, host=pm)
    new = load_stack("dtnu/ts-plain", host=pm)
    assert type(old.solver.child_order) is type(new.solver.child_order)
    dtnu = read_dtnu(EXAMPLES / "cimatti-figure-6-2.json")
    assert str(old.solve(dtnu).status) == str(new.solve(dtnu).status) == "controllable"


def test_child_orders_are_two_step_components() -> None:
    compiled = compile_dtnu(read_dtnu(EXAMPLES / "cimatti-figure-6-2.json"))
    for factory, kind in ((solver.progress_first, ProgressFirstOrder),
                          (solver.creation_order, CreationOrder)):
        order = factory(None)
        assert isinstance(order, kind) and isinstance(order, ChildOrder)
        assert isinstance(order.prepare(compiled), NodeOrder)


def test_one_time_converter() -> None:
    """The DTNU formats and instance checks convert times with the temporal backends'
    one converter (one rule: see tests/plugins/test_temporal_backends.py)."""
    for module in (instance_checks, json_format, thesis_format, cimatti_format):
        assert module.to_time is time_values.to_time
