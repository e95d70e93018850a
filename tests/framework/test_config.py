"""Stack files and option validation: every error names the file, the key and the value."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import pytest

from maneuver.budget import Budget
from maneuver.config import load_stack_file, parse_stack_text
from maneuver.errors import ConfigError
from maneuver.options import build_options


def test_full_stack_parses():
    config = parse_stack_text(
        'problem = "itinerary"\ndescription = "d"\n[solver]\nname = "bnb"\nx = 1\n'
        '[bound]\nname = "zeta"\n[[heuristics]]\nname = "h1"\n[[heuristics]]\nname = "h2"\n'
        '[backend]\nname = "highs"\n[budget]\ntime_limit = 2\nnode_limit = 10\n', "s.toml")
    assert config.solver.name == "bnb" and config.solver.options == {"x": 1}
    assert config.one("bound").name == "zeta"
    assert [h.name for h in config.many("heuristics")] == ["h1", "h2"]
    assert config.budget == Budget(time_limit=2.0, node_limit=10)
    assert config.with_budget(Budget(time_limit=5)).budget == Budget(time_limit=5, node_limit=10)


@pytest.mark.parametrize("text, field", [
    ('problem = "p"\n[solver]\nname = "s"\n[bugdet]\ntime_limit = 1\n', "bugdet"),
    ('[solver]\nname = "s"\n', "problem"),
    ('problem = "p"\n', "solver"),
    ('problem = "p"\n[solver]\nx = 1\n', "solver.name"),
    ('problem = "p"\n[solver]\nname = "s"\n[budget]\ntime_limit = -1\n', "budget.time_limit"),
    ('problem = "p"\n[solver]\nname = "s"\n[budget]\ntime_limt = 1\n', "budget.time_limt"),
    ('problem = "p"\n[solver]\nname = "s"\n[budget]\nnode_limit = 1.5\n', "budget.node_limit"),
    ('problem = "p"\nheuristics = "h"\n[solver]\nname = "s"\n', "heuristics"),
])
def test_bad_stacks_name_the_field(text, field):
    with pytest.raises(ConfigError) as info:
        parse_stack_text(text, "my.toml")
    assert "my.toml" in str(info.value)
    assert f"field '{field}'" in str(info.value)


def test_malformed_toml_names_the_file(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("problem = \n")
    with pytest.raises(ConfigError, match=r"broken\.toml: malformed TOML"):
        load_stack_file(path)


def test_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="cannot read stack file"):
        load_stack_file(tmp_path / "absent.toml")


@dataclass(frozen=True)
class Options:
    order: Literal["nearest", "index"] = "nearest"
    limit: int | None = None
    ratio: float = 0.5
    flag: bool = False
    names: tuple[str, ...] = ()


def test_options_are_converted_and_checked():
    built = build_options(Options, {"limit": 3, "ratio": 1, "names": ["a"]}, source="f",
                          table="solver")
    assert built == Options(limit=3, ratio=1.0, names=("a",))
    assert isinstance(built.ratio, float)


@pytest.mark.parametrize("options, fragment", [
    ({"order": "farthest"}, "expected one of 'nearest', 'index'"),
    ({"limit": "3"}, "expected"),
    ({"flag": 1}, "expected bool"),
    ({"ratio": True}, "expected float"),
    ({"names": [1]}, "expected"),
    ({"ordr": "index"}, "did you mean 'order'"),
])
def test_bad_options_are_rejected(options, fragment):
    with pytest.raises(ConfigError) as info:
        build_options(Options, options, source="stack.toml", table="solver")
    assert fragment in str(info.value)
    assert "stack.toml" in str(info.value)
    key = next(iter(options))
    assert f"solver.{key}" in str(info.value)
