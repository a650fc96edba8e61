"""A sweep's files: the tidy runs table (CSV, Parquet), ``summary.md`` and its plots.

Tables state their convention: mean ± sd (sample standard deviation) over a cell's
episodes, i.e. goals × trials. Plot error bars are the same sd, cut at zero below,
since every metric is a non-negative count or percentage. Methods are compared in
one paired table per domain, the convention of ``cdp_symbolic.evaluation.paired``
(cluster bootstrap by goal, sign-flip test, Holm over the summary, d_z).
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from cdp_symbolic.evaluation.paired import ADJUST, ALPHA, TEST, adjust, labelled_rng
from cdp_symbolic.evaluation.paired import compare as compare_pairs
from cdp_symbolic.evaluation.report import LABELS
from cdp_symbolic.evaluation.sweep_cell import columns
from cdp_symbolic.evaluation.sweep_study import factor_names, option_names
from cdp_symbolic.stats import mean_sd

if TYPE_CHECKING:
    from cdp_symbolic.evaluation.sweep import SweepPlan

PANELS = ("extra_steps", "first_correct", "last_incorrect", "pct_correct")
CONVENTION = "mean ± sd (sample standard deviation) over the cell's episodes (goals × trials)"


def _text(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)  # the shortest string that reads back as the same float
    return str(v)


def to_csv(cols: Sequence[str], rows: Sequence[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([_text(r[c]) for c in cols])
    return buf.getvalue()


def to_parquet(cols: Sequence[str], rows: Sequence[dict[str, Any]]) -> bytes:
    """The same table as Parquet, with types from the values (an all-None column is a
    string column)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrays = []
    for c in cols:
        vals = [r[c] for r in rows]
        present = [v for v in vals if v is not None]
        if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
            kind = pa.int64()
        elif present and all(isinstance(v, int | float) for v in present):
            kind, vals = pa.float64(), [None if v is None else float(v) for v in vals]
        else:
            kind = pa.string()
        arrays.append(pa.array(vals, type=kind))
    buf = io.BytesIO()
    pq.write_table(pa.Table.from_arrays(arrays, names=list(cols)), buf)
    return buf.getvalue()


def build_files(
    plan: SweepPlan, rows: list[dict[str, Any]]
) -> tuple[dict[str, str | bytes], tuple[str, ...]]:

    cols = columns()
    files: dict[str, str | bytes] = {"runs.csv": to_csv(cols, rows)}
    notes: list[str] = []
    try:
        files["runs.parquet"] = to_parquet(cols, rows)
    except ImportError:
        notes.append("runs.parquet skipped: pyarrow is not installed (pip install pyarrow)")
    plots = {}
    for dom in plan.domains:
        plots.update(_plots(dom, [r for r in rows if r["domain"] == dom]))
    files["summary.md"] = summary(plan, rows, list(plots))
    files.update(plots)
    files["study.yaml"] = plan.study.text
    return files, tuple(notes)


def _varying(rows: Sequence[dict[str, Any]]) -> list[str]:
    return [f for f in factor_names() if len({_text(r[f]) for r in rows}) > 1]


def _cells(rows: Sequence[dict[str, Any]], keys: Sequence[str]) -> dict[tuple, list[dict]]:
    out: dict[tuple, list[dict]] = {}  # insertion order = canonical cell order
    for r in rows:
        out.setdefault(tuple(_text(r[k]) for k in keys), []).append(r)
    return out


def summary(plan: SweepPlan, rows: list[dict[str, Any]], plots: list[str]) -> str:
    s = plan.study
    lines = [f"# Sweep: {s.path.name}", ""]
    if s.description:
        lines += [s.description.strip(), ""]
    lines += [
        f"Seed {s.seed}, {s.trials} trial(s) per goal, {len(plan.jobs)} cells, "
        f"{len(rows)} episodes. Every method and configuration faces the same human "
        f"draws (episode seed = SeedSequence([seed, goal, trial])).",
        "",
        f"Each cell: {CONVENTION}. Plot error bars: ± sd, cut at zero. All metrics "
        f"and top-3 variants are in `runs.csv` / `runs.parquet`, one row per "
        f"episode.",
        "",
    ]
    family: list[tuple[str, dict[str, Any]]] = []  # every paired comparison shown
    for dom in plan.domains:
        drows = [r for r in rows if r["domain"] == dom]
        if not drows:
            continue
        vary = _varying(drows)
        fixed = [
            f"{f} = {_text(drows[0][f]) or '(method default)'}"
            for f in option_names()
            if f not in vary
        ]
        bank = plan.domains[dom].bank
        lines += [
            f"## {dom}",
            "",
            f"Goals ({len(plan.goals[dom])}): {', '.join(bank.names[g] for g in plan.goals[dom])}.",
            "",
        ]
        if fixed:
            lines += [f"Fixed: {'; '.join(fixed)}.", ""]
        head = [
            "cell",
            *vary,
            "episodes",
            *(LABELS[m] for m in PANELS),
            "ties decided (% of robot turns)",
        ]
        lines += [
            "| " + " | ".join(head) + " |",
            "|" + "---|" * (len(vary) + 1) + "---:|" * (2 + len(PANELS)),
        ]
        for k, (vals, rs) in enumerate(_cells(drows, factor_names()).items(), 1):
            row = dict(zip(factor_names(), vals, strict=True))
            stats = [mean_sd([float(r[m]) for r in rs]) for m in PANELS]
            turns = sum(r["robot_turns"] for r in rs)
            tied = 100.0 * sum(r["tie_decisions"] for r in rs) / turns if turns else 0.0
            lines.append(
                "| "
                + " | ".join(
                    [
                        str(k),
                        *(row[f] or "default" for f in vary),
                        str(len(rs)),
                        *(f"{st['mean']:.2f} ± {st['sd']:.2f}" for st in stats),
                        f"{tied:.1f}",
                    ]
                )
                + " |"
            )
        lines.append("")
        lines += _paired_lines(drows, s.seed, family)
        for name in plots:
            if name.startswith(f"{_slug(dom)}-"):
                lines += [f"![{name}]({name})", ""]
    adjust(family)  # Holm over the whole summary, then the cells are written
    cells = [_paired_cell(c) for _, c in family]
    return _HOLE.sub(lambda m: cells[int(m.group(1))], "\n".join(lines))


_HOLE = re.compile("\x00(\\d+)\x00")  # a paired cell, filled once Holm has run


def _paired_cell(c: dict[str, Any]) -> str:
    dz = "n/a" if c["d_z"] is None else f"{c['d_z']:+.2f}"
    return (
        f"{c['mean']:+.2f} [{c['ci'][0]:+.2f}, {c['ci'][1]:+.2f}] "
        f"{c['verdict']} (p_holm {c['p_holm']:.3g}, d_z {dz})"
    )


def _paired_lines(
    drows: list[dict[str, Any]], seed: int, family: list[tuple[str, dict[str, Any]]]
) -> list[str]:
    """Each other method against the domain's first, within each configuration of the
    options (one configuration's pairs: no episode counted twice), clustered by goal;
    the cells are placeholders until Holm has run over the whole summary."""
    methods = list(dict.fromkeys(_text(r["method"]) for r in drows))
    if len(methods) < 2:
        return []
    base, opts = methods[0], option_names()
    vary = [f for f in _varying(drows) if f != "method"]
    by: dict[tuple, dict[str, dict[tuple, dict]]] = {}
    for r in drows:
        cfg = tuple(_text(r[f]) for f in opts)
        by.setdefault(cfg, {}).setdefault(_text(r["method"]), {})[(r["goal"], r["trial"])] = r
    out = [
        f"Paired against {base} (method − {base}, same configuration, goal and trial): "
        f"mean [95 % percentile cluster bootstrap CI, goals resampled]; {TEST}; "
        f"{ADJUST} in this summary; verdict at α = {ALPHA}; d_z over episodes.",
        "",
        "| " + " | ".join([*vary, "method", "pairs", "goals", *(LABELS[m] for m in PANELS)]) + " |",
        "|" + "---|" * (len(vary) + 1) + "---:|---:|" + "---|" * len(PANELS),
    ]
    for cfg, ms in by.items():
        ref = ms.get(base)
        if ref is None:
            continue
        vals = dict(zip(opts, cfg, strict=True))
        for m in methods[1:]:
            keys = [k for k in ms.get(m, {}) if k in ref]
            if not keys:
                continue
            goals = [k[0] for k in keys]
            rng = labelled_rng(seed, (drows[0]["domain"], base, m, *cfg))
            cells = []
            for metric in PANELS:
                d = [float(ms[m][k][metric]) - float(ref[k][metric]) for k in keys]
                cells.append(f"\x00{len(family)}\x00")
                family.append((metric, compare_pairs(d, goals, rng)))
            k_goals = len(dict.fromkeys(goals))
            head = [*(vals[f] or "default" for f in vary), m, str(len(keys)), str(k_goals)]
            out.append("| " + " | ".join([*head, *cells]) + " |")
    return [*out, ""]


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]+", "_", text)


def _plots(dom: str, rows: list[dict[str, Any]]) -> dict[str, bytes]:
    """Per method (averaged over the other factors), then one grouped chart per
    varying option: level on x, one bar per method."""
    if not rows:
        return {}
    methods = list(dict.fromkeys(r["method"] for r in rows))
    out = {
        f"{_slug(dom)}-methods.png": _chart(
            f"{dom}: by method (averaged over every other factor)",
            methods,
            [""],
            lambda lv, _m: [r for r in rows if r["method"] == lv],
        )
    }
    for f in _varying(rows):
        if f == "method":
            continue
        levels = list(dict.fromkeys(_text(r[f]) for r in rows))
        out[f"{_slug(dom)}-{_slug(f)}.png"] = _chart(
            f"{dom}: by {f}",
            levels,
            methods,
            lambda lv, m, f=f: [r for r in rows if r["method"] == m and _text(r[f]) == lv],
            xlabel=f,
        )
    return out


def _chart(title: str, levels: list[str], methods: list[str], pick: Any, xlabel: str = "") -> bytes:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3.3 * len(PANELS), 3.6))
    axes = fig.subplots(1, len(PANELS))
    width = 0.8 / len(methods)
    groups = {(lv, m): pick(lv, m) for lv in levels for m in methods}  # once, not per panel
    for ax, metric in zip(axes, PANELS, strict=True):
        for i, m in enumerate(methods):
            stats = [mean_sd([float(r[metric]) for r in groups[lv, m]]) for lv in levels]
            means = [st["mean"] for st in stats]
            low = [min(st["sd"], st["mean"]) for st in stats]  # no bar below zero
            xs = [k + (i - (len(methods) - 1) / 2) * width for k in range(len(levels))]
            colors = [f"C{k % 10}" for k in range(len(levels))] if m == "" else f"C{i % 10}"
            ax.bar(
                xs,
                means,
                width,
                yerr=[low, [st["sd"] for st in stats]],
                capsize=2,
                color=colors,
                label=m,
            )
        ax.set_xticks(range(len(levels)))
        ax.set_xticklabels(
            levels,
            fontsize=7,
            rotation=30 if len(levels) > 3 else 0,
            ha="right" if len(levels) > 3 else "center",
        )
        ax.set_title(LABELS[metric], fontsize=9)
        if xlabel:
            ax.set_xlabel(xlabel, fontsize=8)
    if methods != [""]:
        axes[0].legend(fontsize=6, ncols=max(1, len(methods) // 6))
    fig.suptitle(f"{title}; ± sd", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    return buf.getvalue()
