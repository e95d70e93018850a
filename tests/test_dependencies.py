"""The declared dependency versions are ones the suite passed with, and the README's
test command installs what CI installs."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]


def _declared() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    found = [Requirement(text) for text in project["dependencies"]]
    for extra, items in project["optional-dependencies"].items():
        if extra != "all":
            found += [Requirement(text) for text in items]
    return found


def _constrained() -> dict[str, Version]:
    pinned = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if "==" in line and not line.startswith("#"):
            name, version = line.split("==", 1)
            pinned[canonicalize_name(name)] = Version(version.strip())
    return pinned


def test_every_lower_bound_is_met_by_the_last_green_run():
    pinned = _constrained()
    for requirement in _declared():
        name = canonicalize_name(requirement.name)
        assert name in pinned, f"{requirement.name} is not in constraints.txt"
        assert requirement.specifier.contains(pinned[name], prereleases=True), \
            f"constraints.txt has {name}=={pinned[name]}, outside {requirement}"
        bounds = [Version(spec.version) for spec in requirement.specifier
                  if spec.operator == ">="]
        assert bounds, f"{requirement} declares no lower bound"


def test_the_readme_test_command_installs_what_ci_installs():
    extras = re.compile(r"pip install (?:--quiet )?-e '\.\[([a-z,]+)\]'")
    test_lines = [line for line in (ROOT / "README.md").read_text().splitlines()
                  if "pytest" in line]
    readme = extras.findall("\n".join(test_lines))
    ci = extras.findall((ROOT / ".ci" / "run").read_text())
    assert len(ci) == 1 and readme
    assert sorted(readme[0].split(",")) == sorted(ci[0].split(","))
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    every_extra = set(project["optional-dependencies"]) - {"all", "learn", "plot"}
    assert every_extra <= set(ci[0].split(",")), "an extra the tests need is not installed"
