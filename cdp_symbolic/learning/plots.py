"""Accuracy against prefix length, predictor beside the exact Bayes ceiling (PNG)."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def plot_accuracy(by_length: list[dict[str, Any]], path: Path | str, title: str) -> Path:
    """Write a PNG of top-1/top-3 accuracy per prefix length; return its path."""
    import io

    from matplotlib.figure import Figure

    from cdp_symbolic.artifacts import write_file_atomic

    ks = [r["prefix_length"] for r in by_length]
    fig = Figure(figsize=(7, 4), dpi=120)
    ax = fig.subplots()
    # the ceiling drawn wide and pale underneath, so a predictor on it stays visible
    bayes = {"color": "0.75", "lw": 5, "zorder": 1}
    ax.plot(
        ks, [r["bayes_accuracy_top1"] for r in by_length], "-", label="exact Bayes, top-1", **bayes
    )
    ax.plot(
        ks, [r["bayes_accuracy_top3"] for r in by_length], "--", label="exact Bayes, top-3", **bayes
    )
    ax.plot(
        ks,
        [r["accuracy_top1"] for r in by_length],
        "C0o-",
        ms=3,
        lw=1.2,
        zorder=2,
        label="predictor, top-1",
    )
    ax.plot(
        ks,
        [r["accuracy_top3"] for r in by_length],
        "C1s--",
        ms=3,
        lw=1.2,
        zorder=2,
        label="predictor, top-3",
    )
    ax.set_xlabel("prefix length (observed human steps)")
    ax.set_ylabel("goal accuracy on val prefixes")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=10)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    path = Path(path)
    write_file_atomic(path, buf.getvalue())
    return path
