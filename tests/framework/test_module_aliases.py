"""Moved modules keep their old names for one release, with a warning
(docs/architecture.md, "Deprecated module names")."""

from __future__ import annotations

import importlib
import json
import sys
import warnings

import pytest

from maneuver.module_aliases import install_module_aliases


def _fresh_import(name: str):
    sys.modules.pop(name, None)
    return importlib.import_module(name)


def test_an_old_name_warns_and_holds_the_new_modules_objects():
    import maneuver.problems.itinerary  # noqa: F401  (installs the itinerary's aliases)
    from maneuver.problems.itinerary.paths import prepared

    with pytest.warns(DeprecationWarning, match="paths.prepared"):
        old = _fresh_import("maneuver.problems.itinerary.prepared")
    assert old.PreparedMission is prepared.PreparedMission
    assert old is not prepared


@pytest.mark.parametrize("problem", ["itinerary", "dtnu", "multicriteria"])
def test_every_moved_module_imports_under_its_old_name(problem):
    moved = importlib.import_module(f"maneuver.problems.{problem}").MOVED_MODULES
    assert len(moved) >= 3
    for old, new in moved.items():
        targets = (new,) if isinstance(new, str) else new
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            module = _fresh_import(old)
        for target in targets:
            public = getattr(importlib.import_module(target), "__all__", None) or [
                name for name in vars(importlib.import_module(target))
                if not name.startswith("_")]
            missing = [name for name in public if not hasattr(module, name)]
            assert not missing, f"{old} lacks {missing} of {target}"


def test_a_module_split_in_two_keeps_both_halves_first_one_winning():
    from maneuver.problems.itinerary.formats import graph_formats
    from maneuver.problems.itinerary.maps import loading

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        old = _fresh_import("maneuver.problems.itinerary.graph_formats")
    assert old.read_graph is loading.read_graph
    assert old.graph_from_node_link is graph_formats.graph_from_node_link
    assert old.__doc__ == graph_formats.__doc__


def test_installing_the_same_aliases_twice_adds_one_finder():
    aliases = {"maneuver_alias_probe_old": "json"}
    first = install_module_aliases(aliases, release="0.3")
    second = install_module_aliases(aliases, release="0.3")
    try:
        assert first is second
        assert sum(finder is first for finder in sys.meta_path) == 1
        with pytest.warns(DeprecationWarning, match="goes away in 0.3: import json"):
            module = _fresh_import("maneuver_alias_probe_old")
        assert module.dumps is json.dumps
    finally:
        sys.meta_path.remove(first)
        sys.modules.pop("maneuver_alias_probe_old", None)


def test_an_unknown_name_is_not_found():
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("maneuver.problems.itinerary.no_such_module")
