"""Precomputed CDP tables: M(s, {}) over the reachable done-set space (SPEC §4).

The space is the union over goals of the done-sets a human following that goal can
reach (the order ideals of its network). Below ``limit`` states it is enumerated
exactly; otherwise prefixes of ``samples`` uniformly drawn linearizations per goal are
scored, and the table says so.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cdp_symbolic.inference.cdp import History, score
from cdp_symbolic.policies.bank import PolicyBank
from cdp_symbolic.policies.sampling import sample_sequence

QUANTILE = 0.95


@dataclass(frozen=True, slots=True)
class CdpTable:
    """M(s, {}) per done-set, with how the states were chosen."""

    divergence: str
    theta: float
    exact: bool
    scores: dict[int, float]
    samples_per_goal: int = 0

    def cdps(self) -> dict[int, float]:
        return {s: m for s, m in self.scores.items() if m > self.theta}


def reachable_done_sets(bank: PolicyBank, limit: int) -> set[int] | None:
    """All done-sets reachable by a human following one goal, or None past ``limit``."""
    seen: set[int] = {0}
    for g in bank.goals:
        frontier = [0]
        local = {0}
        while frontier:
            d = frontier.pop()
            for b in g.enabled(d):
                nd = d | (1 << b)
                if nd not in local:
                    local.add(nd)
                    frontier.append(nd)
                    if len(local) + len(seen) > limit:
                        return None
        seen |= local
    return seen


def sampled_done_sets(bank: PolicyBank, rng: np.random.Generator, samples: int) -> set[int]:
    out: set[int] = {0}
    for g in bank.goals:
        for _ in range(samples):
            d = 0
            for b in sample_sequence(g, rng):
                d |= 1 << b
                out.add(d)
    return out


def precompute(bank: PolicyBank, divergence: str, theta: float | None, limit: int,
               rng: np.random.Generator, samples: int,
               progress: Callable[[int, int], None] | None = None) -> CdpTable:
    """Score M(s, {}) (every goal takes part) over the reachable or sampled done-sets.

    ``theta=None`` picks the 95th percentile of the scores: the top 5 % of states are
    the CDPs (the history-agnostic M is high almost everywhere once goals are many).
    When ties at the maximum leave nothing above it, theta drops to the next value.
    """
    states = reachable_done_sets(bank, limit)
    exact = states is not None
    if states is None:
        states = sampled_done_sets(bank, rng, samples)
    ordered = sorted(states)
    scores: dict[int, float] = {}
    for k, d in enumerate(ordered):
        scores[d] = score(bank, d, None, divergence, History.AGNOSTIC)
        if progress is not None and (k % 500 == 0 or k == len(ordered) - 1):
            progress(k + 1, len(ordered))
    if theta is None:
        vals = np.fromiter(scores.values(), float, len(scores))
        theta = float(np.quantile(vals, QUANTILE, method="lower"))
        below = vals[vals < vals.max()]
        if not (vals > theta).any() and below.size:  # ties at the top: keep the maxima
            theta = float(below.max())
    return CdpTable(divergence, theta, exact, scores, 0 if exact else samples)
