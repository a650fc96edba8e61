"""Results as JSON a script reads, a Markdown table a person reads, and bar charts."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from cdp_symbolic.evaluation.metrics import METRICS, aggregate
from cdp_symbolic.scenarios.collab import Episode

LABELS = {
    "first_correct": "first correct guess", "last_incorrect": "last incorrect guess",
    "extra_steps": "extra steps", "pct_correct": "% correct guesses",
    "first_correct_top3": "first correct (top-3)", "last_incorrect_top3": "last incorrect (top-3)",
    "pct_correct_top3": "% correct (top-3)",
}


def results(episodes: Sequence[Episode], methods: Sequence[str],
            config: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {"methods": {}, "config": config}
    for m in methods:
        eps = [e for e in episodes if e.method == m]
        agg = aggregate(eps)
        out["methods"][m] = {k: {"mean": round(v["mean"], 6), "sd": round(v["sd"], 6)}
                             for k, v in agg.items()}
        out["methods"][m]["episodes"] = len(eps)
    lengths = {e.goal: e.goal_steps for e in episodes}
    out["mean_goal_length"] = round(sum(lengths.values()) / len(lengths), 6) if lengths else 0
    return out


def markdown(res: dict[str, Any]) -> str:
    cols = list(METRICS)
    lines = ["| method | episodes | " + " | ".join(LABELS[c] for c in cols) + " |",
             "|---|---:|" + "---:|" * len(cols)]
    for m, r in res["methods"].items():
        cells = [f"{r[c]['mean']:.2f} ± {r[c]['sd']:.2f}" for c in cols]
        lines.append(f"| {m} | {r['episodes']} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append(f"Mean ± sd over goals × trials; mean ground-truth length "
                 f"{res.get('mean_goal_length', 0):.2f} steps.")
    return "\n".join(lines) + "\n"


def bar_chart(res: dict[str, Any], methods: Sequence[str], metrics: Sequence[str],
              title: str) -> bytes:
    """One panel per metric, one bar per method, sd as error bars: PNG bytes."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = [m for m in methods if m in res["methods"]]
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.2 * len(metrics), 3.4))
    axes = [axes] if len(metrics) == 1 else list(axes)
    for ax, metric in zip(axes, metrics, strict=True):
        means = [res["methods"][m][metric]["mean"] for m in methods]
        sds = [res["methods"][m][metric]["sd"] for m in methods]
        ax.bar(range(len(methods)), means, yerr=sds, capsize=3,
               color=[f"C{i}" for i in range(len(methods))])
        ax.set_xticks(range(len(methods)))
        ax.set_xticklabels(methods, rotation=40, ha="right", fontsize=7)
        ax.set_title(LABELS[metric], fontsize=9)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()
