"""The commands the README and docs show run on a user's machine, not only here.

A user's clone or installed package has no ``../shared`` folder (the thesis
benchmarks and maps beside this repository) and an installed package has no
``problems/...`` source paths: a ``maneuver`` command in a code block of the README
or of docs/ must reach examples through ``maneuver examples`` / ``--example`` or
files the text says how to get.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md")])
#: Paths that exist only beside or inside this checkout.
CHECKOUT_ONLY = re.compile(r"(\.\./shared|(?<![\w./-])(problems|framework|plugins)/)")
FENCE = re.compile(r"^```")


def command_lines(page: Path) -> list[tuple[int, str]]:
    """The ``maneuver ...`` lines of the page's fenced code blocks."""
    found, inside = [], False
    for number, line in enumerate(page.read_text(encoding="utf-8").splitlines(), 1):
        if FENCE.match(line.strip()):
            inside = not inside
            continue
        if inside and line.strip().startswith("maneuver "):
            found.append((number, line.strip()))
    return found


def test_the_pages_show_commands() -> None:
    assert len(command_lines(ROOT / "README.md")) > 20  # the scan sees the README's tour


def test_no_command_needs_files_of_this_checkout() -> None:
    bad = [f"{page.relative_to(ROOT)}:{number}: {line}" for page in PAGES
           for number, line in command_lines(page)
           if CHECKOUT_ONLY.search(line.split("#", 1)[0])]
    assert not bad, "\n".join(bad)


def test_no_page_sends_a_user_to_the_checkouts_neighbour() -> None:
    """Prose too: a user's clone has no ``../shared`` beside it, so a page says where
    to get a file (or ships it), never to look there."""
    bad = [f"{page.relative_to(ROOT)}:{number}: {line.strip()}" for page in PAGES
           for number, line in enumerate(page.read_text(encoding="utf-8").splitlines(), 1)
           if "../shared" in line]
    assert not bad, "\n".join(bad)
