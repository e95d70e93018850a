"""The sources, docs and tests speak of the product only: no tracker numbers and no
notes of how it was made, in code, comments, docstrings, docs or program output."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("framework", "plugins", "problems", "docs", "tests")
SUFFIXES = {".py", ".md", ".toml", ".html"}
WORD = "iss" + "ue"
PATTERNS = [
    re.compile(r"(?i)\b" + WORD + r"s?\s*#?\d+"),
    re.compile(r"(?i)\bthe " + WORD + r"'?s\b"),
]


def checked_files() -> list[Path]:
    files = [ROOT / "README.md"]
    for folder in FOLDERS:
        for path in sorted((ROOT / folder).rglob("*")):
            if path.suffix in SUFFIXES and path.is_file() and "__pycache__" not in path.parts:
                files.append(path)
    return [path for path in files if path.resolve() != Path(__file__).resolve()]


def test_no_development_history() -> None:
    found = []
    for path in checked_files():
        lines = path.read_text(encoding="utf-8").splitlines()
        for number, line in enumerate(lines, start=1):
            if any(pattern.search(line) for pattern in PATTERNS):
                found.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()}")
    assert not found, "development history in the project:\n" + "\n".join(found)
