"""Optional plotting for benchmarks: matplotlib is an extra (``maneuver[bench]``)."""

from __future__ import annotations

import sys
from typing import Any


def pyplot_or_none() -> Any | None:
    """``matplotlib.pyplot`` on the file-only Agg backend, or ``None`` with a warning
    naming the extra when matplotlib is not installed (the CSV is still written)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("maneuver: warning: matplotlib is missing, no PNG written: "
              "pip install 'maneuver[bench]'", file=sys.stderr)
        return None
    return plt
