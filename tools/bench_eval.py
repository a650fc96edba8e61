"""Benchmark: the collaborative evaluation grid, and decisions at full robot width.

Runs the paper grid (every goal x ``--trials`` trials x every registered method, each
method's own tree) through ``evaluation.runner.run_jobs`` at 1 and 2 workers, checks
that both give the same bytes, and times ``cdp`` decisions at full robot width
(``Width.FULL``) on seeded episodes: median and p90, wall and CPU. Wall times on a
shared machine are noisy: the load average before and after is part of the output.
Prints one JSON object.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from cdp_symbolic.baselines.registry import METHODS
from cdp_symbolic.compiler.pipeline import load
from cdp_symbolic.evaluation.runner import plan_jobs, run_jobs
from cdp_symbolic.inference.tracker import Tracker
from cdp_symbolic.planning.tree import Expander, Width
from cdp_symbolic.scenarios.collab import Context, human_step

ROOT = Path(__file__).resolve().parent.parent


def grid(dom, methods, trials, seed, workers) -> tuple[float, float, str, int]:
    """(wall s, this process's CPU s, sha256 of the episodes, episodes)."""
    jobs = plan_jobs(methods, len(dom.bank), trials)
    t0, c0 = time.perf_counter(), time.process_time()
    eps = run_jobs(dom.task, dom.bank, jobs, seed, workers)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    h = hashlib.sha256()
    for e in eps:
        h.update(json.dumps(e.to_json(), sort_keys=True).encode())
    return wall, cpu, h.hexdigest(), len(eps)


def full_width_times(dom, goals, seed, per_goal) -> tuple[list[float], list[float]]:
    """Wall and CPU seconds of each ``cdp`` decision at full robot width."""
    tree = replace(METHODS["cdp"].tree, width=Width.FULL)
    policy = METHODS["cdp"].build(dom.bank)
    rng = np.random.default_rng(seed)
    wall: list[float] = []
    cpu: list[float] = []
    for goal in goals:
        ctx = Context(Tracker(dom.task, dom.bank), Expander(dom.task, dom.bank, tree), goal)
        g = dom.bank.goals[goal]
        n = 0
        while not g.is_complete(ctx.tracker.done) and n < per_goal:
            mv = human_step(ctx, goal, rng, 0.0)
            ctx.tracker.apply(mv.agent, mv.step)
            if g.is_complete(ctx.tracker.done):
                break
            t0, c0 = time.perf_counter(), time.process_time()
            dec = policy.decide(ctx, rng)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            n += 1
            if dec.move is not None:
                ctx.tracker.apply(dec.move.agent, dec.move.step)
    return wall, cpu


def _ms(xs: list[float], q: float) -> float:
    if not xs:
        return 0.0
    return round(
        1e3
        * (statistics.median(xs) if q == 0.5 else sorted(xs)[min(len(xs) - 1, int(q * len(xs)))]),
        1,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--domain", default=str(ROOT / "domains" / "kitchen"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--trials", type=int, default=3, help="trials per goal (paper: 3)")
    ap.add_argument("--methods", default=None, help="comma-separated (default: every method)")
    ap.add_argument(
        "--full-goals",
        type=int,
        default=6,
        help="goals (evenly spaced) for the full-width decisions",
    )
    ap.add_argument("--full-per-goal", type=int, default=5, help="full-width decisions per goal")
    ap.add_argument("--skip-grid", action="store_true")
    args = ap.parse_args()
    dom = load(args.domain)
    methods = args.methods.split(",") if args.methods else list(METHODS)
    out: dict = {
        "domain": dom.name,
        "goals": len(dom.bank),
        "trials": args.trials,
        "methods": methods,
        "cpus": os.cpu_count(),
        "load_before": [round(x, 2) for x in os.getloadavg()],
    }
    if not args.skip_grid:
        hashes = {}
        for w in (1, 2):
            # a fresh load each time: the first run's caches would bloat what is shipped
            # to the workers of the second
            wall, cpu, digest, n = grid(load(args.domain), methods, args.trials, args.seed, w)
            out[f"grid_workers_{w}"] = {
                "wall_s": round(wall, 1),
                "main_process_cpu_s": round(cpu, 1),
                "episodes": n,
            }
            hashes[w] = digest
        out["grid_same_bytes_1_vs_2_workers"] = hashes[1] == hashes[2]
    step = max(1, len(dom.bank) // args.full_goals)
    goals = list(range(0, len(dom.bank), step))[: args.full_goals]
    wall, cpu = full_width_times(dom, goals, args.seed, args.full_per_goal)
    out["full_width"] = {
        "decisions": len(wall),
        "median_ms": _ms(wall, 0.5),
        "p90_ms": _ms(wall, 0.9),
        "cpu_median_ms": _ms(cpu, 0.5),
        "cpu_p90_ms": _ms(cpu, 0.9),
    }
    out["load_after"] = [round(x, 2) for x in os.getloadavg()]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
