"""What the policy gradient says of its instances (thesis §4.3.2, Algorithm 3): a line
per instance and the curves PNG.

Why the share of instances where 2-opt from the GCN's order beats 2-opt from a random
order: it is the signal Algorithm 3 learns from (the better converged order is the
one imitated), so its rise is the measure of progress the thesis looks for.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = ["gcn_better_share", "instance_line", "write_policy_curves"]


def gcn_better_share(rows: Sequence[dict[str, float]]) -> float:
    """The share of ``rows`` (instances) where GCN + 2-opt beat random + 2-opt."""
    return float(np.mean([r["gcn_better"] for r in rows])) if rows else math.nan


def instance_line(row: dict[str, float], history: Sequence[dict[str, float]]) -> str:
    """The progress line of an instance: its costs, which start was kept, the share so
    far, its steps and loss, the window, and where its seconds went."""
    return (f"instance {int(row['instance'])}: |M| {int(row['mandatory'])}, 2-opt from GCN "
            f"{row['gcn_cost']:.0f} vs from random {row['random_cost']:.0f} "
            f"({'GCN' if row['gcn_better'] else 'random'} kept); GCN better on "
            f"{gcn_better_share(history):.0%} of {len(history)} (last 20: "
            f"{gcn_better_share(history[-20:]):.0%}); {int(row['steps'])} steps, loss "
            f"{row['loss']:.3f}; window {int(row['window'])}; {row['seconds']:.1f} s "
            f"(order {row['order_seconds']:.1f}, 2-opt {row['improve_seconds']:.1f}, "
            f"training {row['train_seconds']:.1f})")


def write_policy_curves(history: Sequence[dict[str, float]], path: Path,
                        rolling: int = 20) -> Path | None:
    """Three panels per instance: the mean loss of its steps, the share of the last
    ``rolling`` instances where GCN + 2-opt beat random + 2-opt, and the ratio of the
    two converged costs; ``None`` without matplotlib."""
    from maneuver.plotting import pyplot_or_none

    plt = pyplot_or_none()
    if plt is None:
        return None
    x = [r["instance"] for r in history]
    wins = np.array([r["gcn_better"] for r in history], dtype=float)
    kernel = np.ones(min(rolling, len(wins)))
    share = np.convolve(wins, kernel, mode="full")[:len(wins)] / np.minimum(
        np.arange(1, len(wins) + 1), kernel.size)
    figure, axes = plt.subplots(1, 3, figsize=(15, 3.6))
    axes[0].plot(x, [r["loss"] for r in history])
    axes[0].set_title("cross-entropy (mean of the instance's steps)")
    axes[1].plot(x, share)
    axes[1].set_ylim(0, 1)
    axes[1].set_title(f"GCN + 2-opt better than random + 2-opt (last {rolling})")
    axes[2].plot(x, [r["gcn_cost"] / r["random_cost"] if r["random_cost"] else 1.0
                     for r in history])
    axes[2].axhline(1.0, color="grey", linewidth=0.8)
    axes[2].set_title("converged cost: GCN start / random start")
    for axis in axes:
        axis.set_xlabel("instance")
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path
