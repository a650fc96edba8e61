"""Paired comparisons of methods, episode by episode (issue 15, item 4).

Every method faces the same human draws (episode seeds ``[seed, goal, trial]``), so
method B is compared with method A on the differences ``d_i = B_i - A_i`` of the
episodes that share (goal, trial): their mean, a percentile bootstrap 95 % CI drawn
from a seeded generator, and an exact two-sided sign test. No scipy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

BOOTSTRAP = 2000


def sign_test(diffs: Sequence[float]) -> float:
    """Exact two-sided sign test: zero differences are dropped; with n nonzero and k
    the rarer sign, p = min(1, 2 sum_{i <= k} C(n, i) / 2^n) (1.0 when n = 0)."""
    pos = sum(1 for d in diffs if d > 0)
    neg = sum(1 for d in diffs if d < 0)
    n = pos + neg
    if n == 0:
        return 1.0
    k = min(pos, neg)
    tail = sum(math.comb(n, i) for i in range(k + 1))
    return min(1.0, 2.0 * tail / 2**n)


def bootstrap_ci(
    diffs: np.ndarray, rng: np.random.Generator, resamples: int = BOOTSTRAP, level: float = 0.95
) -> tuple[float, float]:
    """Percentile bootstrap CI of the mean of ``diffs`` (resampling episodes)."""
    n = len(diffs)
    if n == 0:
        return 0.0, 0.0
    idx = rng.integers(0, n, size=(resamples, n))
    return _quantiles(diffs[idx].mean(axis=1), level)


def _quantiles(means: np.ndarray, level: float) -> tuple[float, float]:
    lo, hi = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


def paired(
    per_episode: Mapping[str, Sequence[Mapping[str, Any]]],
    methods: Sequence[str],
    metrics: Sequence[str],
    seed: int,
) -> dict[str, Any]:
    """For each method after the first: per metric, the mean of (method - first) over
    the shared (goal, trial) episodes, its 95 % bootstrap CI and the sign-test p.

    ``per_episode[m]`` lists dicts with ``goal``, ``trial`` and every metric. The
    bootstrap resamples the same episode indices for every metric of one pair
    (generator ``SeedSequence([seed, 0x5EED, pair index])``).
    """
    if not methods:
        return {}
    base = methods[0]
    ref = {(e["goal"], e["trial"]): e for e in per_episode.get(base, ())}
    out: dict[str, Any] = {
        "baseline": base,
        "ci": f"95 % percentile bootstrap of the mean difference ({BOOTSTRAP} resamples)",
        "test": "exact sign test",
        "methods": {},
    }
    for i, m in enumerate(methods[1:], start=1):
        pairs = [
            (ref[(e["goal"], e["trial"])], e)
            for e in per_episode.get(m, ())
            if (e["goal"], e["trial"]) in ref
        ]
        n = len(pairs)
        rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5EED, i]))
        idx = rng.integers(0, n, size=(BOOTSTRAP, n)) if n else None
        row: dict[str, Any] = {"episodes": n}
        for metric in metrics:
            d = np.array([float(b[metric]) - float(a[metric]) for a, b in pairs])
            if n:
                lo, hi = _quantiles(d[idx].mean(axis=1), 0.95)
                mean = math.fsum(d.tolist()) / n
            else:
                lo = hi = mean = 0.0
            row[metric] = {
                "mean_diff": round(mean, 6),
                "ci95": [round(lo, 6), round(hi, 6)],
                "sign_p": float(f"{sign_test(d.tolist()):.3g}"),
                "below": int((d < 0).sum()),
                "above": int((d > 0).sum()),
            }
        out["methods"][m] = row
    return out
