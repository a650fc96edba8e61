"""Benchmark: receding-horizon decisions on the kitchen (depth 4).

Plays seeded episodes with the ``cdp`` method and times each decision: the paper's
setting (robot top-5, human top-5) and full-width robot branching (every applicable
robot action, human top-5); the ratio of the two is the cost of full width. No peer
library plans over CC-HTN banks, so there is no cross-library ratio here (successor
generation itself is compared with pddlgym and unified-planning in
bench_successors.py). Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from cdp_symbolic.baselines.registry import METHODS
from cdp_symbolic.compiler.pipeline import load
from cdp_symbolic.inference.tracker import Tracker
from cdp_symbolic.planning.tree import Expander
from cdp_symbolic.scenarios.collab import Context, human_step

ROOT = Path(__file__).resolve().parent.parent


def decision_times(dom, tree, goals, rng, max_decisions, name="cdp") -> list[float]:
    method = METHODS[name]
    policy = method.build(dom.bank)
    times: list[float] = []
    for goal in goals:
        ctx = Context(Tracker(dom.task, dom.bank), Expander(dom.task, dom.bank, tree), goal)
        g = dom.bank.goals[goal]
        while not g.is_complete(ctx.tracker.done) and len(times) < max_decisions:
            mv = human_step(ctx, goal, rng, 0.0)
            ctx.tracker.apply(mv.agent, mv.step)
            if g.is_complete(ctx.tracker.done):
                break
            t0 = time.perf_counter()
            dec = policy.decide(ctx, rng)
            times.append(time.perf_counter() - t0)
            if dec.move is not None:
                ctx.tracker.apply(dec.move.agent, dec.move.step)
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--domain", default=str(ROOT / "domains" / "kitchen"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--decisions", type=int, default=60)
    args = ap.parse_args()
    dom = load(args.domain)
    paper = METHODS["cdp"].tree
    goals = list(range(0, len(dom.bank), max(1, len(dom.bank) // 6)))
    t_paper = decision_times(dom, paper, goals, np.random.default_rng(args.seed), args.decisions)
    full = replace(paper, robot_top=None)
    t_full = decision_times(
        dom, full, goals[:2], np.random.default_rng(args.seed), max(4, args.decisions // 10)
    )
    # the expectimax planners (issue 16), each on its own depth-4 tree; same goals and seed
    expect = {}
    for name in ("expect-entropy", "expect-cdp"):
        t = decision_times(
            dom, METHODS[name].tree, goals, np.random.default_rng(args.seed), args.decisions, name
        )
        expect[f"ms_per_decision_{name}"] = round(1e3 * statistics.median(t), 2)
        expect[f"ms_per_decision_{name}_p90"] = round(1e3 * sorted(t)[int(0.9 * len(t))], 2)
        expect[f"decisions_{name}"] = len(t)
    print(
        json.dumps(
            {
                "domain": dom.name,
                "depth": paper.depth,
                "B": paper.human_top,
                "decisions_paper": len(t_paper),
                "ms_per_decision_paper": round(1e3 * statistics.median(t_paper), 2),
                "ms_per_decision_paper_p90": round(
                    1e3 * sorted(t_paper)[int(0.9 * len(t_paper))], 2
                ),
                "decisions_full_width": len(t_full),
                "ms_per_decision_full_width": round(1e3 * statistics.median(t_full), 2),
                "full_width_over_paper": round(
                    statistics.median(t_full) / statistics.median(t_paper), 1
                ),
                **expect,
            }
        )
    )


if __name__ == "__main__":
    main()
