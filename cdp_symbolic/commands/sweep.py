"""``cdp sweep STUDY.yaml --out DIR [--backend joblib|ray] [--address ADDR] [--workers N]``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cdp_symbolic.commands.output import console, progress_bar


def add_arguments(p: argparse.ArgumentParser) -> None:
    from cdp_symbolic.evaluation.sweep import MAX_EPISODES

    p.add_argument("study", help="a study file (YAML): domains, grid, trials, seed")
    p.add_argument(
        "--out", required=True, help="output folder (runs.csv, runs.parquet, summary.md, plots)"
    )
    p.add_argument(
        "--backend",
        choices=["joblib", "ray"],
        default="joblib",
        help="where cells run: local joblib workers (default) or Ray tasks",
    )
    p.add_argument(
        "--address", default=None, help="a Ray cluster to join (default: start a local one)"
    )
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        help="parallel cells (joblib processes, or the local Ray cluster's CPUs)",
    )
    p.add_argument(
        "--max-episodes",
        type=int,
        default=MAX_EPISODES,
        help=f"refuse a larger study (default {MAX_EPISODES})",
    )
    p.add_argument(
        "--dry-run", action="store_true", help="print the cells and the cost, run nothing"
    )


def run(args: argparse.Namespace) -> int:
    from cdp_symbolic.artifacts import output_policy, write_dir_atomic
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.evaluation.sweep import describe, output_policy_for, plan_sweep, run_sweep
    from cdp_symbolic.evaluation.sweep_study import load_study

    if args.workers < 1:
        raise CdpInputError(f"expected --workers >= 1, found {args.workers}", path="--workers")
    if args.address and args.backend != "ray":
        raise CdpInputError("--address needs --backend ray", path="--address")
    out = console()

    def say(text: str) -> None:  # cells read "cdp[ties=random]": not rich markup
        out.print(text, markup=False, highlight=False)

    study = load_study(args.study)
    for note in study.notices:
        sys.stderr.write(note + "\n")
    plan = plan_sweep(study, Path(args.out), args.max_episodes)
    for note in plan.notes:
        sys.stderr.write(note + "\n")
    per = sorted({plan.episodes(j) for j in plan.jobs})
    say(
        f"{args.study}: {len(plan.jobs)} cells x {'/'.join(map(str, per))} episodes = "
        f"{plan.total_episodes} episodes; {len(plan.cached)} cells cached, "
        f"{len(plan.todo)} to run on {args.backend}"
    )
    if args.dry_run:
        for j in plan.jobs:
            tag = "cached" if plan.keys[j.index] in plan.cached else "to run"
            say(f"  {j.index + 1:>5} {describe(j.cell)}  ({plan.episodes(j)} episodes, {tag})")
        return 0
    with progress_bar() as prog:
        res = run_sweep(
            plan, args.backend, args.workers, args.address, lambda k, n: prog("cells", k, n)
        )
    with output_policy(output_policy_for(plan)):
        write_dir_atomic(Path(args.out), res.files)
    for note in res.notes:
        say(note)
    say(f"ran {res.computed} cells, reused {res.reused} from the cache; {len(res.rows)} rows")
    say(f"wrote {', '.join(sorted(res.files))} to {args.out}")
    return 0
