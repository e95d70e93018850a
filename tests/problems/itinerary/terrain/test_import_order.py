"""Every module of the map, terrain and picture packages imports first, on its own:
an import cycle between them shows up only when a user's first import is the
module in the middle of it (``from maneuver.problems.itinerary.terrain import ...``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[4]
PACKAGES = ("maps", "terrain", "pictures")

PROBE = """
import importlib, sys
failed = []
for name in sys.argv[1:]:
    for loaded in [key for key in sys.modules if key.startswith("maneuver")]:
        del sys.modules[loaded]
    try:
        importlib.import_module(name)
    except ImportError as error:
        failed.append(f"{name}: {error}")
print("\\n".join(failed))
"""


def test_each_module_imports_first():
    names = []
    for package in PACKAGES:
        for path in sorted((ROOT / "problems" / "itinerary" / package).glob("*.py")):
            module = "" if path.stem == "__init__" else f".{path.stem}"
            names.append(f"maneuver.problems.itinerary.{package}{module}")
    assert len(names) > 25
    done = subprocess.run([sys.executable, "-c", PROBE, *names], capture_output=True,
                          text=True, check=True, timeout=300)
    assert done.stdout.strip() == ""
