"""Metrics on hand-made traces (SPEC §8)."""

from __future__ import annotations

import pytest

from cdp_symbolic.evaluation.metrics import (
    episode_metrics,
    extra_steps,
    first_correct,
    last_incorrect,
    mean_sd,
    pct_correct,
)
from cdp_symbolic.scenarios.collab import Episode, TurnRecord


def ep(ranks, steps=None, goal_steps=3):
    steps = steps or ["(s)"] * len(ranks)
    turns = tuple(
        TurnRecord(i + 1, "human" if i % 2 == 0 else "robot", s, (("g", 1.0),), r)
        for i, (r, s) in enumerate(zip(ranks, steps, strict=True))
    )
    return Episode("g", "m", 0, goal_steps, turns)


def test_first_and_last_guesses() -> None:
    e = ep([2, 1, 4, 1, 1])
    assert first_correct(e) == 2 and last_incorrect(e) == 3
    assert first_correct(e, 3) == 1 and last_incorrect(e, 3) == 3
    assert pct_correct(e) == pytest.approx(60.0) and pct_correct(e, 3) == pytest.approx(80.0)


def test_never_right_and_never_wrong() -> None:
    assert first_correct(ep([5, 5])) == 3
    assert last_incorrect(ep([1, 1])) == 0


def test_extra_steps_count_passes_as_nothing() -> None:
    e = ep([1, 1, 1, 1, 1], ["(a)", "(x)", "(b)", None, "(c)"], goal_steps=3)
    assert extra_steps(e) == 1
    assert set(episode_metrics(e)) >= {"first_correct", "pct_correct_top3"}


def test_mean_sd() -> None:
    assert mean_sd([1.0, 3.0]) == {"mean": 2.0, "sd": pytest.approx(2**0.5), "n": 2}
    assert mean_sd([]) == {"mean": 0.0, "sd": 0.0, "n": 0}


def _tied(spec, goal_steps=3):
    """Turns from (ahead, tied) pairs: the true goal behind ``ahead`` and tied with
    ``tied`` goals (itself included)."""
    turns = tuple(
        TurnRecord(i + 1, "human", "(s)", (("g", 1.0),), a + t, ahead=a, tied=t)
        for i, (a, t) in enumerate(spec)
    )
    return Episode("g", "m", 0, goal_steps, turns)


def _brute(spec, k):
    """Every tie-break outcome enumerated: the exact expectations of the three metrics."""
    import itertools
    from fractions import Fraction

    per = [Fraction(max(0, min(t, k - a)), t) for a, t in spec]
    first = last = pct = Fraction(0)
    for hits in itertools.product([True, False], repeat=len(spec)):
        p = Fraction(1)
        for h, c in zip(hits, per, strict=True):
            p *= c if h else 1 - c
        if p == 0:
            continue
        first += p * next((i + 1 for i, h in enumerate(hits) if h), len(spec) + 1)
        last += p * max((i + 1 for i, h in enumerate(hits) if not h), default=0)
        pct += p * Fraction(100 * sum(hits), len(spec))
    return float(first), float(last), float(pct)


@pytest.mark.parametrize(
    "spec",
    [
        [(0, 2), (0, 1), (1, 2), (0, 3)],
        [(0, 30), (0, 2), (0, 2), (2, 1)],
        [(0, 1), (0, 2)],
        [(3, 1), (0, 4), (1, 3)],
    ],
)
@pytest.mark.parametrize("k", [1, 3])
def test_a_tie_gets_its_share_as_a_random_tie_break_would(spec, k) -> None:
    e = _tied(spec)
    first, last, pct = _brute(spec, k)
    assert first_correct(e, k) == pytest.approx(first, abs=1e-12)
    assert last_incorrect(e, k) == pytest.approx(last, abs=1e-12)
    assert pct_correct(e, k) == pytest.approx(pct, abs=1e-12)


def test_the_two_tie_conventions_agree() -> None:
    """cdp eval's per-turn credit equals eval-predictor's topk_credit on one belief."""
    import numpy as np

    from cdp_symbolic.learning.metrics import topk_credit
    from cdp_symbolic.scenarios.collab import standing

    rng = np.random.default_rng(0)
    for _ in range(200):
        b = rng.integers(0, 4, size=6).astype(float) + 0.0
        b = b / b.sum() if b.sum() else np.full(6, 1 / 6)
        g = int(rng.integers(6))
        a, t = standing(b, g)
        rec = TurnRecord(1, "human", "(s)", (), a + t, ahead=a, tied=t)
        for k in (1, 3):
            assert rec.credit(k) == pytest.approx(
                float(topk_credit(b[None, :], np.array([g]), k)[0]), abs=1e-12
            )


def test_ece_of_an_exact_posterior_and_its_stored_copy_agree() -> None:
    """Issue 11: `--model bayes` (exact floats) and `bayes_ece` (the 8-digit stored copy)
    gave 0.00510 vs 0.00414: exact beliefs such as 1/5 and 1/3 sit on the edges of 15
    bins, and rounding moved them across. Bins now snap to the upper edge."""
    import numpy as np

    from cdp_symbolic.learning.metrics import ece

    rng = np.random.default_rng(0)
    rows, truth = [], []
    for k in (3, 5):  # k goals tied at the top: confidence 1/k, on a bin edge
        for _ in range(100):
            p = np.zeros(8)
            p[:k] = 1.0 / k
            rows.append(p)
            truth.append(7)  # never among them: credit 0, below its confidence
    # just below each edge, right half the time (credit 1/2 above the confidence): a
    # belief moved across the edge into their bin changes the ECE
    for top in (0.32, 0.19):
        for _ in range(100):
            rows.append(np.array([top, top] + [(1 - 2 * top) / 6] * 6))
            truth.append(0)
    exact = np.array(rows)
    # the same numbers computed another way (sum of k copies of 1/k ... differs in ulps)
    noisy = exact * (1 + 1e-15 * rng.standard_normal(exact.shape))
    stored = np.vectorize(lambda x: float(f"{x:.8g}"))(exact)
    t = np.array(truth)
    assert abs(ece(exact, t) - ece(stored, t)) < 1e-9
    assert abs(ece(exact, t) - ece(noisy, t)) < 1e-9
