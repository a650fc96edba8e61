"""Paired statistics (issue 15, item 4) against brute force and hand computation."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from cdp_symbolic.evaluation.paired import bootstrap_ci, paired, sign_test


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


def test_bootstrap_ci_approaches_the_exact_bootstrap_distribution() -> None:
    d = np.array([0.0, 1.0, 3.0, -1.0])
    # every one of the 4^4 equally likely resamples
    means = np.sort([np.mean(c) for c in itertools.product(d, repeat=len(d))])
    lo, hi = np.quantile(means, [0.025, 0.975])
    got = bootstrap_ci(d, np.random.default_rng(0), resamples=200_000)
    assert got[0] == pytest.approx(lo, abs=0.13) and got[1] == pytest.approx(hi, abs=0.13)
    assert bootstrap_ci(d, np.random.default_rng(1)) == bootstrap_ci(d, np.random.default_rng(1))


def test_paired_by_hand() -> None:
    a = [{"goal": g, "trial": 0, "x": v} for g, v in zip("pqrs", [1, 2, 3, 4], strict=True)]
    b = [{"goal": g, "trial": 0, "x": v} for g, v in zip("srqp", [4, 3, 5, 0], strict=True)]
    res = paired({"a": a, "b": b}, ["a", "b"], ["x"], seed=0)
    row = res["methods"]["b"]
    # matched by goal: p 0-1, q 5-2, r 3-3, s 4-4 -> diffs -1, 3, 0, 0
    assert row["episodes"] == 4
    assert row["x"]["mean_diff"] == pytest.approx(0.5)
    assert row["x"]["below"] == 1 and row["x"]["above"] == 1
    assert row["x"]["sign_p"] == pytest.approx(1.0)
    lo, hi = row["x"]["ci95"]
    assert -1.0 <= lo <= 0.5 <= hi <= 3.0
    assert res == paired({"a": a, "b": b}, ["a", "b"], ["x"], seed=0)  # seeded
    assert res["baseline"] == "a" and "a" not in res["methods"]
