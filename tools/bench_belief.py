"""Benchmark: exact belief updates and M(s,H) on a domain's full goal set.

Replays seeded solo sequences of every goal; times the float Bayes update
(``inference.belief.update``) against the rational one (``update_exact``, the
reference it is tested against), and M(s,H) (history-conditioned, tv) with cold
caches. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import time
from fractions import Fraction
from pathlib import Path

import numpy as np

from cdp_symbolic.compiler.pipeline import load
from cdp_symbolic.inference.belief import uniform, update, update_exact
from cdp_symbolic.inference.cdp import History, score
from cdp_symbolic.policies.sampling import sample_sequence

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--domain", default=str(ROOT / "domains" / "kitchen"))
    ap.add_argument("--per-goal", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    dom = load(args.domain)
    bank = dom.bank
    rng = np.random.default_rng(args.seed)
    cases = []  # (bit, done) for every human step of every sampled sequence
    for g in bank.goals:
        for _ in range(args.per_goal):
            done = 0
            for b in sample_sequence(g, rng):
                cases.append((b, done))
                done |= 1 << b

    t0 = time.perf_counter()
    beliefs = []
    belief = uniform(bank)
    for b, done in cases:
        if done == 0:
            belief = uniform(bank)
        belief = update(bank, belief, b, done).belief
        beliefs.append(belief)
    t_float = time.perf_counter() - t0

    sub = cases[: max(1, len(cases) // 10)]
    t0 = time.perf_counter()
    exact = [Fraction(1, len(bank))] * len(bank)
    for b, done in sub:
        if done == 0:
            exact = [Fraction(1, len(bank))] * len(bank)
        exact, _ = update_exact(bank, exact, b, done)
    t_exact = (time.perf_counter() - t0) / len(sub)

    for g in bank.goals:  # cold caches for M
        g._dist.clear()
    states = [(done | (1 << b), bel) for (b, done), bel in zip(cases, beliefs, strict=True)]
    t0 = time.perf_counter()
    for done, bel in states:
        score(bank, done, bel, "tv", History.CONDITIONED)
    t_m = (time.perf_counter() - t0) / len(states)

    us_update = 1e6 * t_float / len(cases)
    print(
        json.dumps(
            {
                "domain": dom.name,
                "goals": len(bank),
                "updates": len(cases),
                "us_per_belief_update": round(us_update, 2),
                "us_per_belief_update_exact_rational": round(1e6 * t_exact, 2),
                "speedup_vs_rational": round(1e6 * t_exact / us_update, 1),
                "us_per_M": round(1e6 * t_m, 2),
                "M_states": len(states),
            }
        )
    )


if __name__ == "__main__":
    main()
