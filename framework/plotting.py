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


def finish_axes(axes: Any, *, log: bool = False, legend_size: float = 8) -> None:
    """The benchmarks' common finish of one panel: a light grid (on every decade of
    a log axis), the legend."""
    axes.grid(True, which="both" if log else "major", alpha=0.3)
    axes.legend(fontsize=legend_size)


def save_figure(plt: Any, figure: Any, path: Any, *, dpi: int) -> Any:
    """Lay out, write and close ``figure`` (a PNG next to the benchmark's CSV);
    returns ``path``."""
    figure.tight_layout()
    figure.savefig(path, dpi=dpi)
    plt.close(figure)
    return path
