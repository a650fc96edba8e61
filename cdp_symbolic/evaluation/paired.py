"""Paired comparisons of methods, one convention everywhere (issue 15 item 4, issue 22 item 2).

Every method faces the same human draws (episode seeds ``[seed, goal, trial]``), so
method B is compared with method A on the differences ``d_i = B_i - A_i`` of the
episodes that share (goal, trial). The trials of one goal are correlated, so the goal
is the cluster (trials nested in goals):

- ``mean``: the mean of the paired differences over the pairs;
- ``ci``: a 95 % percentile *cluster* bootstrap: goals are resampled with replacement,
  each goal keeping all its paired differences; generator seeded, so deterministic;
- ``p``: a two-sided sign-flip (permutation) test on the cluster means, statistic
  ``|sum of cluster means|``: exact over all ``2^n`` sign flips when ``n <= 20``
  clusters, else a Monte Carlo of ``FLIPS`` seeded flips, ``p = (1 + hits) / (1 + FLIPS)``;
- ``p_holm``: Holm's step-down adjustment over the family of every comparison in one
  result (every method × metric of one ``results.json``; every cell of one page);
- ``verdict``: *ahead* / *behind* when ``p_holm < ALPHA`` and the mean lies on the
  method's better / worse side, *level* otherwise (the CI alone never decides);
- ``d_z``: mean of the paired differences / their sample sd, over episodes (pairs);
  ``None`` when the sd is 0 and the mean is not.

Sums are math.fsum or numpy reductions on plain arrays (no BLAS), so the same seed
gives the same bytes on any CPU. No scipy.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Hashable, Mapping, Sequence
from typing import Any

import numpy as np

BOOTSTRAP = 2000
FLIPS = 20_000
EXACT_MAX = 20  # clusters up to which every sign flip is enumerated
ALPHA = 0.05
HIGHER_IS_BETTER = frozenset({"pct_correct", "pct_correct_top3"})
D_Z_OVER = "episodes"
TEST = (
    f"two-sided sign-flip test on the goal (cluster) means: exact over all 2^n flips for "
    f"n <= {EXACT_MAX} clusters, else a Monte Carlo of {FLIPS} seeded flips"
)
ADJUST = "Holm step-down over every comparison of the family"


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
    """Percentile bootstrap CI of the mean of ``diffs`` (resampling episodes, each its
    own cluster)."""
    d = np.asarray(diffs, dtype=float)
    return cluster_bootstrap_ci(d, list(range(len(d))), rng, resamples, level)


def clusters_of(diffs: Sequence[float], clusters: Sequence[Hashable]) -> tuple[list, list]:
    """Per cluster, in order of first appearance: (sum of its diffs, its size)."""
    sums: dict[Hashable, list[float]] = {}
    for d, c in zip(diffs, clusters, strict=True):
        sums.setdefault(c, []).append(float(d))
    return [math.fsum(v) for v in sums.values()], [len(v) for v in sums.values()]


def cluster_bootstrap_ci(
    diffs: np.ndarray,
    clusters: Sequence[Hashable],
    rng: np.random.Generator,
    resamples: int = BOOTSTRAP,
    level: float = 0.95,
) -> tuple[float, float]:
    """Percentile CI of the mean paired difference, resampling whole clusters with
    replacement (each resample's mean: its clusters' summed diffs / their pair count)."""
    sums, sizes = clusters_of(list(np.asarray(diffs, dtype=float)), clusters)
    k = len(sums)
    if k == 0:
        return 0.0, 0.0
    idx = rng.integers(0, k, size=(resamples, k))
    s = np.asarray(sums)[idx].sum(axis=1)
    n = np.asarray(sizes, dtype=float)[idx].sum(axis=1)
    return _quantiles(s / n, level)


def _quantiles(means: np.ndarray, level: float) -> tuple[float, float]:
    lo, hi = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


def sign_flip_test(
    means: Sequence[float], rng: np.random.Generator | None = None, flips: int = FLIPS
) -> float:
    """Two-sided sign-flip p of ``|sum(means)|``: exact over all 2^n flips when
    n <= EXACT_MAX (flip sums built one cluster at a time: 2^n floats, no 2^n × n
    matrix), else ``(1 + hits) / (1 + flips)`` over seeded random flips. 1.0 for n = 0."""
    m = [float(x) for x in means]
    n = len(m)
    if n == 0:
        return 1.0
    t = abs(math.fsum(m))
    tol = 1e-9 * max(1.0, math.fsum(abs(x) for x in m))
    if n <= EXACT_MAX:
        sums = np.zeros(1)
        for x in m:
            sums = np.concatenate((sums + x, sums - x))
        return int((np.abs(sums) >= t - tol).sum()) / 2**n
    if rng is None:
        raise ValueError("a Monte Carlo sign-flip test needs a seeded generator")
    signs = rng.integers(0, 2, size=(flips, n)) * 2 - 1
    stats = np.abs((signs * np.asarray(m)).sum(axis=1))
    return (1 + int((stats >= t - tol).sum())) / (1 + flips)


def holm(ps: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p, in the input's order: the i-th smallest p (from 0)
    becomes max over j <= i of min(1, (m - j) p_(j)). Ties keep input order."""
    m = len(ps)
    order = sorted(range(m), key=lambda i: (ps[i], i))
    out = [0.0] * m
    run = 0.0
    for rank, i in enumerate(order):
        run = max(run, min(1.0, (m - rank) * ps[i]))
        out[i] = run
    return out


def d_z(diffs: Sequence[float]) -> float | None:
    """Mean of the paired differences / their sample sd (0 when both are 0; None when
    only the sd is 0 or there are fewer than two pairs with a nonzero mean)."""
    n = len(diffs)
    if n == 0:
        return 0.0
    mean = math.fsum(diffs) / n
    sd = math.sqrt(math.fsum((d - mean) ** 2 for d in diffs) / (n - 1)) if n > 1 else 0.0
    if sd == 0.0:
        return 0.0 if mean == 0.0 else None
    return mean / sd


def verdict(metric: str, mean: float, p_holm: float, alpha: float = ALPHA) -> str:
    """ahead / behind (the method's better / worse side, by the adjusted test), else level."""
    if p_holm >= alpha or mean == 0.0:
        return "level"
    better = (mean > 0) == (metric in HIGHER_IS_BETTER)
    return "ahead" if better else "behind"


def ci_method(n_clusters: int, resamples: int = BOOTSTRAP) -> str:
    """How the CI was made; below 20 clusters it is descriptive only (a percentile
    bootstrap over so few goals undercovers), and the verdict rests on the exact test."""
    text = (
        f"95 % percentile cluster bootstrap by goal ({n_clusters} clusters, {resamples} resamples)"
    )
    if 0 < n_clusters < EXACT_MAX:
        text += "; descriptive with fewer than 20 clusters: the exact sign-flip test decides"
    return text


def compare(
    diffs: Sequence[float],
    clusters: Sequence[Hashable],
    rng: np.random.Generator,
    resamples: int = BOOTSTRAP,
    idx: np.ndarray | None = None,
) -> dict[str, Any]:
    """One comparison (no Holm yet): mean, ci, ci_method, p, d_z, n_pairs, n_clusters,
    below, above. ``idx``: cluster resample indices to reuse (the same resamples for
    every metric of one pair); drawn from ``rng`` when None. ``rng`` also drives the
    Monte Carlo flips past EXACT_MAX clusters."""
    d = [float(x) for x in diffs]
    n = len(d)
    sums, sizes = clusters_of(d, clusters)
    k = len(sums)
    if n == 0:
        lo = hi = mean = 0.0
    else:
        mean = math.fsum(d) / n
        if idx is None:
            idx = rng.integers(0, k, size=(resamples, k))
        s = np.asarray(sums)[idx].sum(axis=1)
        w = np.asarray(sizes, dtype=float)[idx].sum(axis=1)
        lo, hi = _quantiles(s / w, 0.95)
    dz = d_z(d)
    return {
        "mean": round(mean, 6),
        "ci": [round(lo, 6), round(hi, 6)],
        "ci_method": ci_method(k, resamples),
        "p": float(f"{sign_flip_test([s / z for s, z in zip(sums, sizes, strict=True)], rng):.6g}"),
        "d_z": None if dz is None else round(dz, 6),
        "n_pairs": n,
        "n_clusters": k,
        "below": sum(1 for x in d if x < 0),
        "above": sum(1 for x in d if x > 0),
    }


def labelled_rng(seed: int, key: Sequence[Any]) -> np.random.Generator:
    """A generator per comparison from the seed and the comparison's own labels (its
    numbers do not depend on which other comparisons a page holds)."""
    h = hashlib.sha256("\x1f".join(map(str, key)).encode("utf-8")).digest()
    words = [int.from_bytes(h[i : i + 4], "little") for i in range(0, 32, 4)]
    return np.random.default_rng(np.random.SeedSequence([seed, 0x5EED, *words]))


def adjust(rows: Sequence[tuple[str, dict[str, Any]]]) -> None:
    """Holm over the family ``rows`` of (metric, comparison): sets p_holm and verdict."""
    adj = holm([r["p"] for _, r in rows])
    for (metric, r), q in zip(rows, adj, strict=True):
        r["p_holm"] = float(f"{q:.6g}")
        r["verdict"] = verdict(metric, r["mean"], r["p_holm"])


def paired(
    per_episode: Mapping[str, Sequence[Mapping[str, Any]]],
    methods: Sequence[str],
    metrics: Sequence[str],
    seed: int,
) -> dict[str, Any]:
    """For each method after the first, per metric, the comparison (method - first)
    over the shared (goal, trial) episodes, clustered by goal; Holm over every
    method × metric of the result.

    ``per_episode[m]`` lists dicts with ``goal``, ``trial`` and every metric. The
    bootstrap resamples the same goals for every metric of one pair (generator
    ``SeedSequence([seed, 0x5EED, pair index])``).
    """
    if not methods:
        return {}
    base = methods[0]
    ref = {(e["goal"], e["trial"]): e for e in per_episode.get(base, ())}
    out: dict[str, Any] = {
        "baseline": base,
        "ci": f"95 % percentile cluster bootstrap by goal ({BOOTSTRAP} resamples)",
        "test": TEST,
        "adjust": ADJUST + " (every method × metric here)",
        "alpha": ALPHA,
        "d_z": f"mean / sd of the paired differences over {D_Z_OVER}",
        "methods": {},
    }
    family: list[tuple[str, dict[str, Any]]] = []
    for i, m in enumerate(methods[1:], start=1):
        pairs = [
            (ref[(e["goal"], e["trial"])], e)
            for e in per_episode.get(m, ())
            if (e["goal"], e["trial"]) in ref
        ]
        goals = [b["goal"] for _, b in pairs]
        k = len(dict.fromkeys(goals))
        rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5EED, i]))
        idx = rng.integers(0, k, size=(BOOTSTRAP, k)) if k else None
        row: dict[str, Any] = {"episodes": len(pairs)}
        for metric in metrics:
            d = [float(b[metric]) - float(a[metric]) for a, b in pairs]
            row[metric] = compare(d, goals, rng, BOOTSTRAP, idx)
            family.append((metric, row[metric]))
        out["methods"][m] = row
    adjust(family)
    return out
