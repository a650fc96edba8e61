"""Turn a finished ``cdp sweep`` folder into the study page (issue 15, item 7).

    python tools/study_report.py build/collaborative --out docs/collaborative-study.md

For every other method and every configuration (domain and the non-method factors),
ours is compared with it episode by episode: the same goal, trial and configuration,
hence the same human draws. Each cell of the tables is the mean paired difference
ours - theirs with a 95 % percentile bootstrap CI over the episode pairs, and a
verdict: *ahead* when the CI lies wholly on the better side, *behind* when wholly on
the worse side, *level* otherwise. Every configuration in the sweep appears.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from cdp_symbolic.evaluation.paired import bootstrap_ci, sign_test
from cdp_symbolic.evaluation.report import LABELS

HIGHER_IS_BETTER = {"pct_correct", "pct_correct_top3"}
PANELS = ("extra_steps", "first_correct", "last_incorrect", "pct_correct")
# Sec. 4 of the paper, kitchen, mean extra steps; registry names that stand for each
PAPER = {"cdp": 0.70, "igm-original": 7.02, "vanilla-cdp": 9.46, "bd-original": 11.0}
EPISODE = ("goal", "trial")
TITLE = "# Collaborative study"


def read_runs(folder: Path) -> tuple[list[str], list[dict[str, str]]]:
    with open(folder / "runs.csv", newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        return list(reader.fieldnames or []), list(reader)


def verdict(metric: str, lo: float, hi: float) -> str:
    better_up = metric in HIGHER_IS_BETTER
    if (lo > 0 and better_up) or (hi < 0 and not better_up):
        return "ahead"
    if (hi < 0 and better_up) or (lo > 0 and not better_up):
        return "behind"
    return "level"


def compare(
    rows: list[dict[str, str]],
    config_cols: list[str],
    ours: str,
    other: str,
    metrics: list[str],
    seed: int,
    resamples: int,
) -> dict[tuple, dict]:
    """config -> {"n": pairs, metric: (mean diff, lo, hi, verdict)} for ours vs other."""
    by: dict[str, dict[tuple, dict[str, str]]] = {ours: {}, other: {}}
    for r in rows:
        if r["method"] in by:
            by[r["method"]][tuple(r[c] for c in (*config_cols, *EPISODE))] = r
    paired: dict[tuple, list[tuple[dict, dict]]] = defaultdict(list)
    for key, a in by[ours].items():
        if key in by[other]:
            paired[key[: len(config_cols)]].append((a, by[other][key]))
    out = {}
    for cfg, pairs in paired.items():
        res: dict = {"n": len(pairs)}
        for m in metrics:
            d = np.array([float(a[m]) - float(b[m]) for a, b in pairs])
            lo, hi = bootstrap_ci(d, np.random.default_rng(seed), resamples)
            res[m] = (float(d.mean()), lo, hi, verdict(m, lo, hi), sign_test(d.tolist()))
        out[cfg] = res
    return out


def _fmt(x: float) -> str:
    return f"{x:+.2f}".replace("-", "−")


def _label(value: str) -> str:
    return value or "default"


def closest_to_paper(rows: list[dict[str, str]], config_cols: list[str]) -> list[str]:
    """The kitchen configuration whose mean extra steps come nearest the paper's."""
    sums: dict[tuple, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        if r["domain"] == "kitchen" and r["method"] in PAPER:
            sums[tuple(r[c] for c in config_cols)][r["method"]].append(float(r["extra_steps"]))
    full = {
        cfg: {m: sum(v) / len(v) for m, v in ms.items()}
        for cfg, ms in sums.items()
        if set(ms) == set(PAPER)
    }
    if not full:
        return [
            f"No kitchen configuration ran all of {', '.join(PAPER)}, so none can be set "
            "against the paper's figures.",
            "",
        ]
    rms = {
        cfg: float(np.sqrt(np.mean([(ms[m] - PAPER[m]) ** 2 for m in PAPER])))
        for cfg, ms in full.items()
    }
    best = min(rms, key=lambda c: (rms[c], c))
    ms = full[best]
    ranked = sorted(PAPER, key=lambda m: ms[m]) == sorted(PAPER, key=PAPER.get)
    near = ranked and all(abs(ms[m] - PAPER[m]) <= 0.5 * PAPER[m] for m in PAPER)
    desc = ", ".join(
        f"{c} = {_label(v)}" for c, v in zip(config_cols, best, strict=True) if c != "domain"
    )
    lines = [
        f"Closest kitchen configuration (least RMS distance of mean extra steps over "
        f"{', '.join(PAPER)}): {desc}; RMS {rms[best]:.2f} steps.",
        "",
        "| method | paper | this configuration |",
        "|---|---:|---:|",
    ]
    lines += [f"| {m} | {PAPER[m]:.2f} | {ms[m]:.2f} |" for m in PAPER]
    lines += [
        "",
        (
            "It comes near the paper (its ranking holds and every mean is within 50 % of "
            "the paper's)."
            if near
            else "No configuration comes near the paper's figures (near: the paper's ranking "
            "holds and every mean lies within 50 % of the paper's)."
        ),
        "",
    ]
    return lines


def option_effects(
    rows: list[dict[str, str]],
    config_cols: list[str],
    ours: str,
    defaults: dict[str, str],
    seed: int,
    resamples: int,
) -> list[str]:
    """For ours: each non-default level of each option against its default level, paired
    by domain, goal, trial and every other factor (extra steps)."""
    mine = [r for r in rows if r["method"] == ours]
    lines = [
        "| domain | option | level (vs default) | pairs | extra steps |",
        "|---|---|---|---:|---|",
    ]
    for f in config_cols[1:]:
        levels = list(dict.fromkeys(r[f] for r in mine))
        if len(levels) < 2 or defaults.get(f) not in levels:
            continue
        rest = [c for c in config_cols if c != f]
        base = {
            (*(r[c] for c in rest), r["goal"], r["trial"]): r for r in mine if r[f] == defaults[f]
        }
        for lv in levels:
            if lv == defaults[f]:
                continue
            for dom in dict.fromkeys(r["domain"] for r in mine):
                d = np.array(
                    [
                        float(r["extra_steps"]) - float(b["extra_steps"])
                        for r in mine
                        if r[f] == lv
                        and r["domain"] == dom
                        and (b := base.get((*(r[c] for c in rest), r["goal"], r["trial"])))
                    ]
                )
                if len(d) == 0:
                    continue
                lo, hi = bootstrap_ci(d, np.random.default_rng(seed), resamples)
                word = {"ahead": "better", "behind": "worse", "level": "level"}[
                    verdict("extra_steps", lo, hi)
                ]
                lines.append(
                    f"| {dom} | {f} | {_label(lv)} (vs {_label(defaults[f])}) | "
                    f"{len(d)} | {_fmt(float(d.mean()))} [{_fmt(lo)}, {_fmt(hi)}] "
                    f"{word} |"
                )
    return lines if len(lines) > 2 else ["No option varies for this method.", ""]


def _defaults() -> dict[str, str]:
    from cdp_symbolic.evaluation.options import EvalOptions

    return {
        k: "" if v is None else (repr(v) if isinstance(v, float) else str(v))
        for k, v in EvalOptions().to_json().items()
    }


def report(
    folder: Path, ours: str, seed: int, resamples: int, study: str = "studies/collaborative.yaml"
) -> str:
    from cdp_symbolic.evaluation.metrics import METRICS

    cols, rows = read_runs(folder)
    if not rows:
        raise SystemExit(f"{folder / 'runs.csv'}: no rows")
    config_cols = [c for c in cols[: cols.index("goal")] if c != "method"]
    metrics = [m for m in METRICS if m in cols]
    methods = list(dict.fromkeys(r["method"] for r in rows))
    if ours not in methods:
        raise SystemExit(f"{folder / 'runs.csv'}: no rows of method {ours!r}")
    others = [m for m in methods if m != ours]
    shown = [m for m in PANELS if m in metrics]
    lines = [
        f"{TITLE}: {ours} against every other method",
        "",
        f"Generated from `{folder}/runs.csv` ({len(rows)} episodes, methods: "
        f"{', '.join(methods)}). Regenerate with `cdp sweep {study} --out {folder}` "
        f"and `python tools/study_report.py {folder} --out PAGE`.",
        "",
        f"Each cell: the mean paired difference {ours} − other over episodes that share "
        f"domain, goal, trial and every non-method factor (the same human draws), with a "
        f"95 % percentile bootstrap CI ({resamples} resamples, seed {seed}) and the exact "
        f"two-sided sign test's p (`cdp_symbolic.evaluation.paired`). *ahead*: the "
        f"CI lies wholly on {ours}'s better side (fewer steps or turns, more % correct); "
        f"*behind*: wholly on the worse side; *level*: the CI holds 0.",
        "",
    ]
    comps = {o: compare(rows, config_cols, ours, o, metrics, seed, resamples) for o in others}
    lines += [
        "## Headline: configurations where ours is ahead / level / behind",
        "",
        "| domain | against | " + " | ".join(LABELS[m] for m in shown) + " |",
        "|---|---|" + "---|" * len(shown),
    ]
    domains = list(dict.fromkeys(r["domain"] for r in rows))
    for dom in domains:
        for o in others:
            res = [v for k, v in comps[o].items() if k[0] == dom]
            cells = []
            for m in shown:
                count = defaultdict(int)
                for v in res:
                    count[v[m][3]] += 1
                cells.append(f"{count['ahead']} / {count['level']} / {count['behind']}")
            lines.append(f"| {dom} | {o} | " + " | ".join(cells) + " |")
    lines += ["", "## Against the paper's figures", "", *closest_to_paper(rows, config_cols)]
    lines += [
        f"## The options, for {ours}: each level against today's default",
        "",
        "Paired difference level − default of extra steps over episodes that share "
        "domain, goal, trial and every other factor; *better* / *worse*: the CI "
        "excludes 0.",
        "",
        *option_effects(rows, config_cols, ours, _defaults(), seed, resamples),
        "",
    ]
    for dom in domains:
        drows = [r for r in rows if r["domain"] == dom]
        vary = [c for c in config_cols[1:] if len({r[c] for r in drows}) > 1]
        fixed = [f"{c} = {_label(drows[0][c])}" for c in config_cols[1:] if c not in vary]
        lines += [f"## {dom}", ""]
        if fixed:
            lines += [f"Fixed: {'; '.join(fixed)}.", ""]
        for o in others:
            lines += [
                f"### {ours} vs {o}",
                "",
                "| " + " | ".join([*vary, "pairs", *(LABELS[m] for m in shown)]) + " |",
                "|" + "---|" * len(vary) + "---:|" + "---|" * len(shown),
            ]
            for cfg, v in comps[o].items():
                if cfg[0] != dom:
                    continue
                vals = dict(zip(config_cols, cfg, strict=True))
                cells = [
                    f"{_fmt(v[m][0])} [{_fmt(v[m][1])}, {_fmt(v[m][2])}] {v[m][3]} "
                    f"(p {v[m][4]:.3g})"
                    for m in shown
                ]
                lines.append(
                    "| "
                    + " | ".join([*(_label(vals[c]) for c in vary), str(v["n"]), *cells])
                    + " |"
                )
            lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("sweep_dir", type=Path, help="a folder written by cdp sweep")
    p.add_argument("--out", type=Path, help="write the page here (default: stdout)")
    p.add_argument("--ours", default="cdp", help="the method the others are set against")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    p.add_argument("--resamples", type=int, default=2000, help="bootstrap resamples")
    p.add_argument(
        "--study",
        default="studies/collaborative.yaml",
        help="the study file named in the page's regenerate line",
    )
    args = p.parse_args(argv)
    text = report(args.sweep_dir, args.ours, args.seed, args.resamples, args.study)
    if args.out is None:
        sys.stdout.write(text)
    else:
        from cdp_symbolic.artifacts import OutputPolicy, write_file_atomic

        if args.out.exists() and not args.out.read_text(encoding="utf-8").startswith(TITLE):
            raise SystemExit(f"{args.out} exists and is not a study page; not replacing it")
        # replacing an earlier page is the point of --out; anything else was refused above
        write_file_atomic(args.out, text, OutputPolicy(command="study_report", force=True))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
