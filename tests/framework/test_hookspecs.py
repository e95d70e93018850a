"""The registration hooks are written out in ``maneuver/hookspecs.py``, one per kind.

They used to be generated into the module's globals, invisible to readers, IDEs and
type checkers.  Now they are plain functions, and this test keeps them equal to the
kinds of :mod:`maneuver.specs`: one hook per kind, named by the kind, documented
with the spec class it returns, and a kind a plugin package declares later still
gets its hook from ``later_kind_hookspecs``.
"""

from __future__ import annotations

import ast
import inspect
from dataclasses import dataclass
from typing import ClassVar

import maneuver.hookspecs as hookspecs
from maneuver.specs import SPEC_KINDS, ComponentSpec, component_kind


def _written_hooks() -> dict[str, ast.FunctionDef]:
    tree = ast.parse(inspect.getsource(hookspecs))
    return {node.name: node for node in tree.body if isinstance(node, ast.FunctionDef)
            and any(isinstance(d, ast.Name) and d.id == "hookspec"
                    for d in node.decorator_list)}


def test_one_written_registration_hook_per_kind() -> None:
    written = {name for name in _written_hooks() if name.startswith("maneuver_register_")}
    assert written == {cls.hook_name() for cls in SPEC_KINDS.values()}
    assert set(hookspecs.REGISTRATION_HOOKS) == written


def test_each_hook_names_the_spec_it_returns() -> None:
    for cls in SPEC_KINDS.values():
        doc = ast.get_docstring(_written_hooks()[cls.hook_name()]) or ""
        assert f":class:`~maneuver.specs.{cls.__name__}`" in doc, cls.hook_name()
    assert hookspecs.later_kind_hookspecs() is None  # nothing left to generate


def test_a_kind_declared_later_still_gets_a_hook() -> None:
    @component_kind
    @dataclass(frozen=True, kw_only=True)
    class SampleSpec(ComponentSpec):
        """A kind a plugin package declares."""

        kind: ClassVar[str] = "sample_for_hooks"
        plural: ClassVar[str] = "samples_for_hooks"

    try:
        later = hookspecs.later_kind_hookspecs()
        assert later is not None and hasattr(later, SampleSpec.hook_name())
    finally:
        del SPEC_KINDS["sample_for_hooks"]
