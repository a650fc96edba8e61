"""Accuracy against prefix length, predictor beside the exact Bayes ceiling (PNG)."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def plot_accuracy(by_length: list[dict[str, Any]], path: Path | str, title: str) -> Path:
    """Write a PNG of top-1/top-3 accuracy per prefix length; return its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ks = [r["prefix_length"] for r in by_length]
    fig, ax = plt.subplots(figsize=(7, 4), dpi=120)
    # the ceiling drawn wide and pale underneath, so a predictor on it stays visible
    bayes = {"color": "0.75", "lw": 5, "zorder": 1}
    ax.plot(ks, [r["bayes_accuracy_top1"] for r in by_length], "-", label="exact Bayes, top-1",
            **bayes)
    ax.plot(ks, [r["bayes_accuracy_top3"] for r in by_length], "--", label="exact Bayes, top-3",
            **bayes)
    ax.plot(ks, [r["accuracy_top1"] for r in by_length], "C0o-", ms=3, lw=1.2, zorder=2,
            label="predictor, top-1")
    ax.plot(ks, [r["accuracy_top3"] for r in by_length], "C1s--", ms=3, lw=1.2, zorder=2,
            label="predictor, top-3")
    ax.set_xlabel("prefix length (observed human steps)")
    ax.set_ylabel("goal accuracy on val prefixes")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=10)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
