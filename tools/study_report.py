"""Turn a finished ``cdp sweep`` folder into the study page (issue 15, item 7).

    python tools/study_report.py build/collaborative --out docs/collaborative-study.md

For every other method and every configuration (domain and the non-method factors),
ours is compared with it episode by episode: the same goal, trial and configuration,
hence the same human draws. Each cell of the tables is the mean paired difference
ours - theirs with a 95 % percentile cluster bootstrap CI (goals resampled, each with
its trials), the sign-flip test's p on the goal means, Holm-adjusted over every
comparison on the page, d_z over episodes, and a verdict from the adjusted test:
*ahead* / *behind* when p_holm < 0.05 and the mean is on ours' better / worse side,
*level* otherwise (``cdp_symbolic.evaluation.paired``). Each comparison uses one
configuration's pairs only: no episode is counted twice. Every configuration in the
sweep appears.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from cdp_symbolic.evaluation.paired import ALPHA, HIGHER_IS_BETTER, adjust, ci_method
from cdp_symbolic.evaluation.paired import compare as compare_pairs
from cdp_symbolic.evaluation.paired import labelled_rng as _rng
from cdp_symbolic.evaluation.report import LABELS

__all__ = ["HIGHER_IS_BETTER", "report"]
PANELS = ("extra_steps", "first_correct", "last_incorrect", "pct_correct")
# Sec. 4 of the paper, kitchen, mean extra steps; registry names that stand for each
PAPER = {"cdp": 0.70, "igm-original": 7.02, "vanilla-cdp": 9.46, "bd-original": 11.0}
EPISODE = ("goal", "trial")
TITLE = "# Collaborative study"


def read_runs(folder: Path) -> tuple[list[str], list[dict[str, str]]]:
    with open(folder / "runs.csv", newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        return list(reader.fieldnames or []), list(reader)


def compare(
    rows: list[dict[str, str]],
    config_cols: list[str],
    ours: str,
    other: str,
    metrics: list[str],
    seed: int,
    resamples: int,
) -> dict[tuple, dict]:
    """config -> {"n": pairs, metric: comparison dict} for ours vs other, clustered by
    goal within each configuration (Holm and verdicts are set later, over the page)."""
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
        goals = [a["goal"] for a, _ in pairs]
        rng = _rng(seed, (ours, other, *cfg))
        k = len(dict.fromkeys(goals))
        idx = rng.integers(0, k, size=(resamples, k))
        for m in metrics:
            d = [float(a[m]) - float(b[m]) for a, b in pairs]
            res[m] = compare_pairs(d, goals, rng, resamples, idx)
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
) -> list[tuple[tuple[str, str, str, str, str], dict]]:
    """For ours: each non-default level of each option against its default level, on
    extra steps. Each comparison is one configuration's pairs: the other options at
    their defaults (a factor with no default, e.g. a noise level, gives one row per
    value), paired by goal and trial -- so no default episode is reused across rows.
    Returns ((domain, option, level, default, rest), comparison) pairs."""
    mine = [r for r in rows if r["method"] == ours]
    out: list[tuple[tuple[str, str, str, str, str], dict]] = []
    for f in config_cols[1:]:
        levels = list(dict.fromkeys(r[f] for r in mine))
        if len(levels) < 2 or defaults.get(f) not in levels:
            continue
        rest = [c for c in config_cols[1:] if c != f]
        pinned = [c for c in rest if c in defaults]
        free = [c for c in rest if c not in defaults]
        at_default = [r for r in mine if all(r[c] == defaults[c] for c in pinned)]
        base = {
            (r["domain"], *(r[c] for c in free), r["goal"], r["trial"]): r
            for r in at_default
            if r[f] == defaults[f]
        }
        for lv in levels:
            if lv == defaults[f]:
                continue
            groups: dict[tuple, list[tuple[dict, dict]]] = defaultdict(list)
            for r in at_default:
                if r[f] != lv:
                    continue
                key = (r["domain"], *(r[c] for c in free))
                b = base.get((*key, r["goal"], r["trial"]))
                if b is not None:
                    groups[key].append((r, b))
            for key, pairs in groups.items():
                d = [float(r["extra_steps"]) - float(b["extra_steps"]) for r, b in pairs]
                goals = [r["goal"] for r, _ in pairs]
                rng = _rng(seed, ("option", ours, f, lv, *key))
                desc = "; ".join(f"{c} = {_label(v)}" for c, v in zip(free, key[1:], strict=True))
                out.append(
                    (
                        (key[0], f, _label(lv), _label(defaults[f]), desc),
                        compare_pairs(d, goals, rng, resamples),
                    )
                )
    return out


def option_lines(effects: list[tuple[tuple[str, str, str, str, str], dict]]) -> list[str]:
    if not effects:
        return [
            "No option varies for this method (or no configuration has the other "
            "options at their defaults).",
            "",
        ]
    lines = [
        "| domain | option | level (vs default) | other factors | pairs | goals | "
        "extra steps [95 % cluster CI] | p_holm | d_z |",
        "|---|---|---|---|---:|---:|---|---:|---:|",
    ]
    for (dom, f, lv, dv, desc), c in effects:
        word = {"ahead": "better", "behind": "worse", "level": "level"}[c["verdict"]]
        lines.append(
            f"| {dom} | {f} | {lv} (vs {dv}) | {desc or '—'} | {c['n_pairs']} | "
            f"{c['n_clusters']} | {_fmt(c['mean'])} [{_fmt(c['ci'][0])}, {_fmt(c['ci'][1])}] "
            f"{word} | {c['p_holm']:.3g} | {_dz(c)} |"
        )
    return lines


def _dz(c: dict) -> str:
    return "n/a" if c["d_z"] is None else _fmt(c["d_z"])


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
        f"Each cell: the mean paired difference {ours} − other over the episodes of one "
        f"configuration that share domain, goal, trial and every non-method factor (the "
        f"same human draws); a {ci_method(0, resamples).replace('(0 clusters, ', '(')}"
        f" (seed {seed}; trials nested in goals); p_holm: the two-sided sign-flip test "
        f"on the goal means (exact over all 2^n flips up to 20 goals, else a seeded "
        f"Monte Carlo), Holm-adjusted over every comparison on this page "
        f"(`cdp_symbolic.evaluation.paired`); d_z: mean / sd of the paired differences "
        f"over episodes. *ahead*: p_holm < {ALPHA} and the mean on {ours}'s better side "
        f"(fewer steps or turns, more % correct); *behind*: p_holm < {ALPHA} on the worse "
        f"side; *level*: otherwise. With n goals no sign-flip p falls below 2 / 2^n, so "
        f"a domain with 5 or fewer goals can only be *level*.",
        "",
    ]
    comps = {o: compare(rows, config_cols, ours, o, metrics, seed, resamples) for o in others}
    effects = option_effects(rows, config_cols, ours, _defaults(), seed, resamples)
    family = [(m, v[m]) for o in others for v in comps[o].values() for m in shown]
    family += [("extra_steps", c) for _, c in effects]
    adjust(family)  # Holm over the page: every cell shown below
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
                    count[v[m]["verdict"]] += 1
                cells.append(f"{count['ahead']} / {count['level']} / {count['behind']}")
            lines.append(f"| {dom} | {o} | " + " | ".join(cells) + " |")
    lines += ["", "## Against the paper's figures", "", *closest_to_paper(rows, config_cols)]
    lines += [
        f"## The options, for {ours}: each level against today's default",
        "",
        "Paired difference level − default of extra steps, each row one configuration: "
        "the other options at their defaults, paired by goal and trial (no episode "
        "counted in two rows); *better* / *worse*: p_holm < "
        f"{ALPHA} (Holm over the whole page).",
        "",
        *option_lines(effects),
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
                "| " + " | ".join([*vary, "pairs", "goals", *(LABELS[m] for m in shown)]) + " |",
                "|" + "---|" * len(vary) + "---:|---:|" + "---|" * len(shown),
            ]
            for cfg, v in comps[o].items():
                if cfg[0] != dom:
                    continue
                vals = dict(zip(config_cols, cfg, strict=True))
                cells = [
                    f"{_fmt(v[m]['mean'])} [{_fmt(v[m]['ci'][0])}, {_fmt(v[m]['ci'][1])}] "
                    f"{v[m]['verdict']} (p_holm {v[m]['p_holm']:.3g}, d_z {_dz(v[m])})"
                    for m in shown
                ]
                lines.append(
                    "| "
                    + " | ".join(
                        [
                            *(_label(vals[c]) for c in vary),
                            str(v["n"]),
                            str(v[shown[0]]["n_clusters"] if shown else 0),
                            *cells,
                        ]
                    )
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
