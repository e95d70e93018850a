"""docs/writing-a-plugin.md's package works as written: its plugin module, its
``pyproject.toml`` and its stack file are taken from the page, built and installed
with pip, found through the entry point and solved with from another process."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

GUIDE = Path(__file__).resolve().parents[2] / "docs" / "writing-a-plugin.md"


def _section(text: str, heading: str) -> str:
    start = text.index(heading)
    end = text.find("\n## ", start + len(heading))
    return text[start:end if end != -1 else None]


def _blocks(text: str, language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", text, flags=re.S)


def test_the_guides_package_installs_and_solves(tmp_path):
    text = GUIDE.read_text(encoding="utf-8")
    plugin_code = _blocks(_section(text, "## 1. Implement registration hooks"), "python")[0]
    pyproject = next(block for block in _blocks(_section(text, "## 2. Package it"), "toml")
                     if "[build-system]" in block)
    stack = _blocks(_section(text, "## 3. Select it from a stack file"), "toml")[0]
    package = tmp_path / "maneuver-toy"
    (package / "my_package").mkdir(parents=True)
    (package / "pyproject.toml").write_text(pyproject)
    (package / "my_package" / "__init__.py").write_text("")
    (package / "my_package" / "toy_plugin.py").write_text(plugin_code)
    site = tmp_path / "site"
    done = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                           "--no-build-isolation", "--no-index", "--target", str(site),
                           str(package)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    (tmp_path / "toy.toml").write_text(stack)
    (tmp_path / "instance.json").write_text(json.dumps({"groups": [[3, 1], [2, 5]]}))
    environment = {**os.environ, "PYTHONPATH": str(site)}
    environment.pop("MANEUVER_DISABLE_PLUGIN_AUTOLOAD", None)

    def maneuver(*arguments: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-c",
                               "import sys; from maneuver.cli.main import main; "
                               "sys.exit(main())", *arguments],
                              capture_output=True, text=True, timeout=120, cwd=tmp_path,
                              env=environment)

    listed = maneuver("plugins")
    assert listed.returncode == 0, listed.stderr
    rows = [line for line in listed.stdout.splitlines() if "toy_exhaustive" in line]
    assert rows and "maneuver-toy" in rows[0]
    solved = maneuver("solve", "--stack", "toy.toml", "instance.json", "--json")
    assert solved.returncode == 0, solved.stderr
    result = json.loads(solved.stdout)
    assert result["status"] == "optimal"
    assert result["solution"]["choice"] == [1.0, 2.0]
    assert result["objective"] == 3.0 + 1.5  # the stack's penalty
