"""Paired statistics (issue 15 item 4, issue 22 item 2) against brute force and hand
computation."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from cdp_symbolic.evaluation.paired import (
    bootstrap_ci,
    cluster_bootstrap_ci,
    d_z,
    holm,
    paired,
    sign_flip_test,
    sign_test,
    verdict,
)


def _brute_sign(diffs):
    """P(a split at least as lopsided as observed) over all 2^n equally likely signs."""
    nz = [d for d in diffs if d != 0]
    n = len(nz)
    if n == 0:
        return 1.0
    k = min(sum(d > 0 for d in nz), sum(d < 0 for d in nz))
    extreme = sum(
        1 for signs in itertools.product([0, 1], repeat=n) if min(sum(signs), n - sum(signs)) <= k
    )
    return extreme / 2**n


@pytest.mark.parametrize(
    "diffs",
    [
        [1, 1, 1, 1, 1],
        [1, -1, 2, 0, 3, 4],
        [0, 0],
        [],
        [-1] * 7 + [1] * 2,
        [1, -1, 1, -1],
        [2] * 10 + [-1],
    ],
)
def test_sign_test_is_the_exact_binomial(diffs) -> None:
    assert sign_test(diffs) == pytest.approx(_brute_sign(diffs), abs=1e-12)


def test_sign_test_by_hand() -> None:
    assert sign_test([1, 1, 1, 1, 1]) == pytest.approx(2 / 32)
    assert sign_test([1, 1, 1, -1]) == pytest.approx(2 * 5 / 16)


def test_holm_by_hand() -> None:
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.5, 0.01]) == pytest.approx([0.5, 0.02])
    assert holm([0.4, 0.4, 0.9]) == pytest.approx([1.0, 1.0, 1.0])  # capped at 1
    assert holm([]) == []


def test_sign_flip_by_hand() -> None:
    assert sign_flip_test([1.0, 2.0, 0.5]) == pytest.approx(2 / 8)
    # flips of [1, 1, -3]: sums +-1+-1-+3; |sum| >= 1 in all 8 -> p = 1
    assert sign_flip_test([1.0, 1.0, -3.0]) == pytest.approx(1.0)
    # [3, 1, 1]: |sum| >= 5 only for all-plus / all-minus
    assert sign_flip_test([3.0, 1.0, 1.0]) == pytest.approx(2 / 8)
    # [3, 1, -1] observed 3; flip sums 3+-1+-1 = 5, 3, 3, 1 and their negatives
    assert sign_flip_test([3.0, 1.0, -1.0]) == pytest.approx(6 / 8)
    assert sign_flip_test([]) == 1.0
    assert sign_flip_test([0.0, 0.0]) == 1.0


@pytest.mark.parametrize("seed", range(4))
def test_sign_flip_exact_is_brute_force(seed) -> None:
    r = np.random.default_rng(seed)
    m = list(r.integers(-3, 4, size=int(r.integers(1, 9))).astype(float) / 3)
    t = abs(sum(m))
    hits = sum(
        abs(sum(s * x for s, x in zip(signs, m, strict=True))) >= t - 1e-9
        for signs in itertools.product([1, -1], repeat=len(m))
    )
    assert sign_flip_test(m) == pytest.approx(hits / 2 ** len(m))


def test_sign_flip_monte_carlo_past_twenty_clusters() -> None:
    m = [1.0] * 15 + [-1.0] * 10  # 25 clusters: Monte Carlo
    with pytest.raises(ValueError):
        sign_flip_test(m)
    got = sign_flip_test(m, np.random.default_rng(0))
    # exact: P(|2 Binom(25, 1/2) - 25| >= 5)
    exact = sum(__import__("math").comb(25, k) for k in range(26) if abs(2 * k - 25) >= 5) / 2**25
    assert got == pytest.approx(exact, abs=0.015)
    assert got == sign_flip_test(m, np.random.default_rng(0))


def test_bootstrap_ci_approaches_the_exact_bootstrap_distribution() -> None:
    d = np.array([0.0, 1.0, 3.0, -1.0])
    # every one of the 4^4 equally likely resamples
    means = np.sort([np.mean(c) for c in itertools.product(d, repeat=len(d))])
    lo, hi = np.quantile(means, [0.025, 0.975])
    got = bootstrap_ci(d, np.random.default_rng(0), resamples=200_000)
    assert got[0] == pytest.approx(lo, abs=0.13) and got[1] == pytest.approx(hi, abs=0.13)
    assert bootstrap_ci(d, np.random.default_rng(1)) == bootstrap_ci(d, np.random.default_rng(1))


def test_cluster_bootstrap_resamples_whole_goals() -> None:
    # goal a: diffs (0, 2), goal b: (4, 4) -> cluster resamples: aa 1, ab/ba 2.5, bb 4
    d = np.array([0.0, 2.0, 4.0, 4.0])
    g = ["a", "a", "b", "b"]
    rng = np.random.default_rng(0)
    lo, hi = cluster_bootstrap_ci(d, g, rng, resamples=20_000, level=0.5)
    # quartiles of {1 w.p. 1/4, 2.5 w.p. 1/2, 4 w.p. 1/4}
    assert (lo, hi) == (pytest.approx(1.0, abs=1.5), pytest.approx(4.0, abs=1.5))
    lo, hi = cluster_bootstrap_ci(d, g, np.random.default_rng(1), resamples=5000, level=0.99)
    assert lo == 1.0 and hi == 4.0  # only the three cluster mixtures occur
    # an episode bootstrap would reach 0 (four zeros) and 2/4-mixtures cluster bootstrap can't
    means = {round(x, 9) for x in _all_cluster_means(d, g)}
    assert means == {1.0, 2.5, 4.0}


def _all_cluster_means(d, g):
    by = {}
    for x, c in zip(d, g, strict=True):
        by.setdefault(c, []).append(x)
    cl = list(by.values())
    for pick in itertools.product(range(len(cl)), repeat=len(cl)):
        xs = [x for i in pick for x in cl[i]]
        yield sum(xs) / len(xs)


def test_d_z_and_verdict() -> None:
    assert d_z([1.0, 2.0, 3.0]) == pytest.approx(2.0)  # mean 2, sd 1
    assert d_z([0.0, 0.0]) == 0.0 and d_z([1.0, 1.0]) is None and d_z([]) == 0.0
    assert verdict("extra_steps", -1.0, 0.01) == "ahead"
    assert verdict("extra_steps", 1.0, 0.01) == "behind"
    assert verdict("pct_correct", 1.0, 0.01) == "ahead"
    assert verdict("extra_steps", -1.0, 0.05) == "level"  # the adjusted test decides


def test_paired_by_hand() -> None:
    a = [{"goal": g, "trial": 0, "x": v} for g, v in zip("pqrs", [1, 2, 3, 4], strict=True)]
    b = [{"goal": g, "trial": 0, "x": v} for g, v in zip("srqp", [4, 3, 5, 0], strict=True)]
    res = paired({"a": a, "b": b}, ["a", "b"], ["x"], seed=0)
    row = res["methods"]["b"]
    # matched by goal: p 0-1, q 5-2, r 3-3, s 4-4 -> diffs -1, 3, 0, 0
    assert row["episodes"] == 4
    x = row["x"]
    assert x["mean"] == pytest.approx(0.5) and x["n_pairs"] == 4 and x["n_clusters"] == 4
    assert x["below"] == 1 and x["above"] == 1
    # flips of cluster means (-1, 3, 0, 0): |sum| >= 2 for +-(−1+3) and +-(1+3): 16 of 16
    assert x["p"] == pytest.approx(1.0) and x["p_holm"] == pytest.approx(1.0)
    assert x["verdict"] == "level" and x["d_z"] == pytest.approx(
        0.5 / np.std([-1, 3, 0, 0], ddof=1)
    )
    lo, hi = x["ci"]
    assert -1.0 <= lo <= 0.5 <= hi <= 3.0 and "cluster" in x["ci_method"]
    assert res == paired({"a": a, "b": b}, ["a", "b"], ["x"], seed=0)  # seeded
    assert res["baseline"] == "a" and "a" not in res["methods"]
    json.dumps(res, allow_nan=False)


def test_paired_clusters_by_goal_and_holm_over_the_family() -> None:
    # 6 goals x 2 trials; b is 1 step worse on every episode, c equal on every one
    a = [{"goal": f"g{g}", "trial": t, "x": 2.0, "y": 1.0} for g in range(6) for t in range(2)]
    b = [dict(e, x=3.0) for e in a]
    c = [dict(e) for e in a]
    res = paired({"a": a, "b": b, "c": c}, ["a", "b", "c"], ["x", "y"], seed=3)
    bx = res["methods"]["b"]["x"]
    assert bx["n_pairs"] == 12 and bx["n_clusters"] == 6
    assert bx["p"] == pytest.approx(2 / 64)  # exact over 2^6 flips of the goal means
    # family of 4 (b, c) x (x, y): b.x is the smallest p -> x 4
    assert bx["p_holm"] == pytest.approx(4 * 2 / 64)
    assert bx["verdict"] == "level" and bx["ci"] == [1.0, 1.0] and bx["d_z"] is None
    assert res["methods"]["c"]["y"]["p_holm"] == 1.0


def test_sweep_summary_pairs_within_one_configuration_with_holm() -> None:
    from cdp_symbolic.evaluation.sweep_output import _HOLE, _paired_cell, _paired_lines
    from cdp_symbolic.evaluation.sweep_study import option_names

    rows = []
    for method, v in (("cdp", 0), ("igm", 1)):
        for g in range(8):
            for t in range(2):
                r = dict.fromkeys(option_names())
                r.update(domain="x", method=method, goal=g, trial=t, extra_steps=v)
                r.update(first_correct=1, last_incorrect=1, pct_correct=50.0)
                rows.append(r)
    family: list = []
    lines = _paired_lines(rows, 0, family)
    assert len(family) == 4  # one pair of methods x 4 metrics
    from cdp_symbolic.evaluation.paired import adjust

    adjust(family)
    cells = [_paired_cell(c) for _, c in family]
    text = _HOLE.sub(lambda m: cells[int(m.group(1))], "\n".join(lines))
    # 8 goals: p = 2 / 2^8, x 4 comparisons
    assert "| igm | 16 | 8 | +1.00 [+1.00, +1.00] behind (p_holm 0.0312, d_z n/a) |" in text
