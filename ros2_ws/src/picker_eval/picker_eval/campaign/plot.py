"""campaign.png: success rate and mean cycle time per cell, each with its 95 % interval (from tables.summarise)."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def plot(summary: dict[str, Any], out: Path, title: str) -> Path | None:
    """Write the two-panel plot to `out`; None when no cell has a figure to show."""
    cells = [c for c in summary["cells"] if c["success_rate"] is not None or c["mean_cycle_s"] is not None]
    if not cells:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(max(7.0, 1.4 * len(cells) + 3.0), 4.2))
    x = list(range(len(cells)))
    labels = [c["key"] for c in cells]
    for ax, key, ci, ylabel in ((axes[0], "success_rate", "success_ci95", "success rate (ripe reachable fruit)"),
                                (axes[1], "mean_cycle_s", "mean_cycle_ci95", "mean cycle per fruit (sim s)")):
        for i, c in zip(x, cells):
            v = c[key]
            if v is None:
                continue
            lo, hi = c[ci] if c[ci] else (v, v)
            ax.errorbar([i], [v], yerr=[[v - lo], [hi - v]], fmt="o", capsize=5, color="C0")
            ax.annotate(f"{v:.3g}\n{c['runs_completed']} runs", (i, v), textcoords="offset points",
                        xytext=(8, -4), fontsize=7)
        ax.set_xticks(x)
        ax.set_xticklabels(labels, rotation=20, ha="right", fontsize=8)
        ax.set_ylabel(ylabel)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylim(0.0, 1.05)
    fig.suptitle(f"{title}: 95 % intervals (Wilson for success, bootstrap for cycle)", fontsize=9)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
