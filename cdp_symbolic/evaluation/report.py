"""Results as JSON a script reads, a Markdown table a person reads, and bar charts."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from cdp_symbolic.evaluation.metrics import (
    METRICS,
    detection,
    episode_metrics,
    mean_sd,
    mean_se,
    robot_wasted,
)
from cdp_symbolic.evaluation.paired import paired
from cdp_symbolic.scenarios.collab import Episode

LABELS = {
    "first_correct": "first correct guess",
    "last_incorrect": "last incorrect guess",
    "extra_steps": "extra steps",
    "pct_correct": "% correct guesses",
    "first_correct_top3": "first correct (top-3)",
    "last_incorrect_top3": "last incorrect (top-3)",
    "pct_correct_top3": "% correct (top-3)",
}


def results(
    episodes: Sequence[Episode], methods: Sequence[str], config: dict[str, Any]
) -> dict[str, Any]:
    """Mean and sd per method and metric, tie decisions, and the paired comparison of
    every method with the first one listed."""
    out: dict[str, Any] = {"methods": {}, "config": config}
    per: dict[str, list[dict[str, Any]]] = {}
    for m in methods:
        eps = [e for e in episodes if e.method == m]
        per[m] = [dict(episode_metrics(e), goal=e.goal, trial=e.trial) for e in eps]
        out["methods"][m] = {}
        for k in METRICS:
            v = mean_sd([p[k] for p in per[m]])
            out["methods"][m][k] = {"mean": round(v["mean"], 6), "sd": round(v["sd"], 6)}
        out["methods"][m]["episodes"] = len(eps)
        robot = sum(1 for e in eps for t in e.turns if "ties" in t.terms)
        out["methods"][m]["tie_decisions"] = {
            "decisions": robot,
            "tied": sum(e.tie_decisions for e in eps),
        }
    if any(e.switches for e in episodes):  # only then: a study without switches keeps its bytes
        for m in methods:
            out["methods"][m]["switching"] = switching_summary(
                [e for e in episodes if e.method == m]
            )
    out["paired"] = paired(per, methods, METRICS, int(config.get("seed", 0)))
    lengths = {e.goal: e.goal_steps for e in episodes}
    out["mean_goal_length"] = round(sum(lengths.values()) / len(lengths), 6) if lengths else 0
    return out


def switching_summary(episodes: Sequence[Episode]) -> dict[str, Any]:
    """Over one method's episodes: how many had a switch, the redetected fraction, the
    detection delay (mean ± se over the redetected ones) and the robot's wasted steps."""
    det = [d for d in (detection(e) for e in episodes) if d is not None]
    delays = [d for _, d in det if d is not None]
    delay = mean_se(delays)
    wasted = mean_sd([robot_wasted(e) for e in episodes])
    return {
        "switched": len(det),
        "redetected": round(sum(h for h, _ in det) / len(det), 6) if det else 0.0,
        "detection_delay": {
            "mean": round(delay["mean"], 6),
            "se": round(delay["se"], 6),
            "n": delay["n"],
        },
        "robot_wasted": {"mean": round(wasted["mean"], 6), "sd": round(wasted["sd"], 6)},
    }


def switching_markdown(res: dict[str, Any]) -> list[str]:
    rows = [(m, r["switching"]) for m, r in res["methods"].items() if "switching" in r]
    if not rows:
        return []
    out = [
        "",
        "Goal switches (metrics above are against the final goal): detection delay = "
        "human steps from the last switch until the MAP goal is the new goal (mean ± se "
        "over redetected episodes; ties count their share).",
        "",
        "| method | episodes with a switch | redetected | detection delay | "
        "robot steps outside the final goal |",
        "|---|---:|---:|---:|---:|",
    ]
    for m, w in rows:
        d, r = w["detection_delay"], w["robot_wasted"]
        out.append(
            f"| {m} | {w['switched']} | {100 * w['redetected']:.1f} % | "
            f"{d['mean']:.2f} ± {d['se']:.2f} (n={d['n']}) | "
            f"{r['mean']:.2f} ± {r['sd']:.2f} |"
        )
    return out


def markdown(res: dict[str, Any]) -> str:
    cols = list(METRICS)
    domain = res.get("config", {}).get("domain")
    lines = [f"## {domain}: collaborative results", ""] if domain else []
    lines += [
        "| method | episodes | " + " | ".join(LABELS[c] for c in cols) + " |",
        "|---|---:|" + "---:|" * len(cols),
    ]
    for m, r in res["methods"].items():
        cells = [f"{r[c]['mean']:.2f} ± {r[c]['sd']:.2f}" for c in cols]
        lines.append(f"| {m} | {r['episodes']} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append(
        f"Mean ± sd (sample standard deviation) over goals × trials; mean "
        f"ground-truth length {res.get('mean_goal_length', 0):.2f} steps. "
        "A guess tied with the true goal counts its share (a random tie-break)."
    )
    lines += switching_markdown(res)
    lines += _config_lines(res)
    lines += _ties_lines(res)
    lines += paired_markdown(res)
    return "\n".join(lines) + "\n"


def _config_lines(res: dict[str, Any]) -> list[str]:
    cfg = res.get("config", {})
    if not cfg:
        return []
    opts = cfg.get("options", {})
    out = [
        "",
        f"Domain {cfg.get('domain', '?')}; belief model: "
        f"{cfg.get('belief', 'exact Bayes filter')}; human noise ε = {cfg.get('epsilon', 0)};"
        f" seed {cfg.get('seed', 0)}, {cfg.get('trials', '?')} trial(s) per goal.",
    ]
    if opts:
        out.append(
            "Options: "
            + ", ".join(f"{k} = {'per method' if v is None else v}" for k, v in opts.items())
            + "."
        )
    trees = cfg.get("trees", {})
    if trees:
        out += ["", "| method | tree and tie rule |", "|---|---|"]
        out += [f"| {m} | {t} |" for m, t in trees.items()]
    return out


def _ties_lines(res: dict[str, Any]) -> list[str]:
    rows = [
        (m, r["tie_decisions"])
        for m, r in res["methods"].items()
        if r.get("tie_decisions", {}).get("decisions")
    ]
    if not rows:
        return []
    out = [
        "",
        "Robot decisions at which two or more first moves tied for the best cost "
        "(so the tie rule decided):",
        "",
        "| method | decisions | tied | % |",
        "|---|---:|---:|---:|",
    ]
    for m, t in rows:
        out.append(
            f"| {m} | {t['decisions']} | {t['tied']} | {100 * t['tied'] / t['decisions']:.1f} |"
        )
    return out


def paired_markdown(res: dict[str, Any]) -> list[str]:
    """Per method: mean difference from the first method [95 % cluster CI], Holm p,
    verdict and d_z."""
    pr = res.get("paired") or {}
    if not pr.get("methods"):
        return []
    cols = list(METRICS)
    out = [
        "",
        f"Paired against {pr['baseline']} (same goal and trial, so the same human "
        "draws): mean difference (method − baseline) [95 % percentile cluster bootstrap "
        "CI, goals resampled], Holm-adjusted p of the sign-flip test on the goal means "
        f"(family: every cell of this table), verdict (α = {pr['alpha']}), d_z over "
        "episodes.",
        "",
        "| method | episodes | goals | " + " | ".join(LABELS[c] for c in cols) + " |",
        "|---|---:|---:|" + "---:|" * len(cols),
    ]
    for m, r in pr["methods"].items():
        cells = [
            f"{r[c]['mean']:+.2f} [{r[c]['ci'][0]:+.2f}, {r[c]['ci'][1]:+.2f}] "
            f"p_holm={r[c]['p_holm']:.3g} {r[c]['verdict']} d_z="
            + ("n/a" if r[c]["d_z"] is None else f"{r[c]['d_z']:+.2f}")
            for c in cols
        ]
        k = r[cols[0]]["n_clusters"] if cols else 0
        out.append(f"| {m} | {r['episodes']} | {k} | " + " | ".join(cells) + " |")
    return out


def bar_chart(
    res: dict[str, Any], methods: Sequence[str], metrics: Sequence[str], title: str
) -> bytes:
    """One panel per metric, one bar per method, ± sd whiskers clipped at 0 (every
    metric is a count or a percentage): PNG bytes."""
    import io

    from matplotlib.figure import Figure  # no pyplot state, no backend switch

    methods = [m for m in methods if m in res["methods"]]
    fig = Figure(figsize=(3.2 * len(metrics), 3.4))
    axes = fig.subplots(1, len(metrics))
    axes = [axes] if len(metrics) == 1 else list(axes)
    for ax, metric in zip(axes, metrics, strict=True):
        means = [res["methods"][m][metric]["mean"] for m in methods]
        sds = [res["methods"][m][metric]["sd"] for m in methods]
        lower = [min(s, mu) for s, mu in zip(sds, means, strict=True)]
        ax.bar(
            range(len(methods)),
            means,
            yerr=[lower, sds],
            capsize=3,
            color=[f"C{i}" for i in range(len(methods))],
        )
        ax.set_xticks(range(len(methods)))
        ax.set_xticklabels(methods, rotation=40, ha="right", fontsize=7)
        ax.set_title(LABELS[metric], fontsize=9)
    fig.suptitle(f"{title} (mean; whiskers ± 1 sd, clipped at 0)", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    return buf.getvalue()
