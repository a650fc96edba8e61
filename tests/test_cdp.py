"""Divergences, M(s,H), CDP sets and the precomputed table (SPEC §4)."""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cdp_symbolic.htn.model import Goal, GoalSet, chain, clique
from cdp_symbolic.inference.cdp import (
    History,
    cdp_set,
    decisive_steps,
    dist_matrix,
    informativeness,
    score,
)
from cdp_symbolic.inference.divergence import DIVERGENCES, default_theta, divergence
from cdp_symbolic.inference.precompute import precompute, reachable_done_sets
from cdp_symbolic.policies import build_bank


def direct(name: str, p: np.ndarray, q: np.ndarray) -> float:
    """Textbook formulas, written independently of the vectorised registry."""
    if name == "tv":
        return 0.5 * sum(abs(a - b) for a, b in zip(p, q, strict=True))
    if name == "l1":
        return sum(abs(a - b) for a, b in zip(p, q, strict=True))
    if name == "hellinger":
        return float(
            np.sqrt(0.5 * sum((np.sqrt(a) - np.sqrt(b)) ** 2 for a, b in zip(p, q, strict=True)))
        )
    if name == "js":
        return _js_exact(p, q)
    if name == "count":
        return float(any((a > 0) != (b > 0) for a, b in zip(p, q, strict=True)))
    if name == "disjoint":
        return float(not any(a > 0 and b > 0 for a, b in zip(p, q, strict=True)))
    raise KeyError(name)


def _js_exact(p: np.ndarray, q: np.ndarray) -> float:
    """JS in bits with exact rational mixtures (0 log 0 = 0).

    scipy's reference returns inf for subnormal inputs such as [0, 0, 1, 5e-324], where
    0.5 * 5e-324 underflows to 0; the ratio a / m is taken exactly here, so it cannot.
    """
    from fractions import Fraction
    from math import log2

    total = Fraction(0)
    for a, b in zip(p, q, strict=True):
        fa, fb = Fraction(float(a)), Fraction(float(b))
        m = (fa + fb) / 2
        for x in (fa, fb):
            if x > 0:
                total += x * Fraction(log2(x / m))
    return float(total / 2)


def test_js_reference_survives_subnormals() -> None:
    p, q = np.array([0, 0, 1, 5e-324]), np.array([0.25, 0.25, 0.25, 0.25])
    assert divergence("js", p, q) == pytest.approx(_js_exact(p, q), abs=1e-12)
    assert np.isfinite(_js_exact(p, q))


probs = st.lists(st.floats(0, 1), min_size=4, max_size=4).filter(lambda v: sum(v) > 1e-3)


@pytest.mark.parametrize("name", sorted(DIVERGENCES))
@settings(max_examples=30, deadline=None)
@given(probs, probs, probs)
def test_every_divergence_matches_its_formula(name, a, b, c) -> None:
    mat = np.array([a, b, c], float)
    mat /= mat.sum(axis=1, keepdims=True)
    for i, j in combinations(range(3), 2):
        got = divergence(name, mat[i], mat[j])
        assert got == pytest.approx(direct(name, mat[i], mat[j]), abs=1e-9)
        assert got == pytest.approx(divergence(name, mat[j], mat[i]), abs=1e-12)
        assert divergence(name, mat[i], mat[i]) == pytest.approx(0.0, abs=1e-9)
    total = sum(direct(name, mat[i], mat[j]) for i, j in combinations(range(3), 2))
    assert informativeness(mat, name) == pytest.approx(total, abs=1e-9)
    w = np.array([0.5, 0.3, 0.2])
    wt = sum(w[i] * w[j] * direct(name, mat[i], mat[j]) for i, j in combinations(range(3), 2))
    assert informativeness(mat, name, w) == pytest.approx(wt, abs=1e-9)


@pytest.mark.parametrize("name", sorted(DIVERGENCES))
@settings(max_examples=30, deadline=None)
@given(probs, probs, probs)
def test_every_divergence_record_keeps_its_fields(name, a, b, c) -> None:
    """The fields callers read (not the name) hold for every registry entry."""
    d = DIVERGENCES[name]
    assert d.name == name
    mat = np.array([a, b, c], float)
    mat /= mat.sum(axis=1, keepdims=True)
    dm = d.matrix(mat)
    assert dm.shape == (3, 3) and np.allclose(dm, dm.T) and np.allclose(np.diag(dm), 0.0)
    assert dm.max() <= d.pair_max + 1e-12
    if d.count_form:
        assert set(np.unique(dm)) <= {0.0, 1.0}
        assert default_theta(name, 3) == default_theta(name, 30) == 4.0
    else:
        assert default_theta(name, 4) == pytest.approx(3.0 * d.pair_max)
    if d.tv_multiple is not None:
        assert dm == pytest.approx(d.tv_multiple * DIVERGENCES["tv"].matrix(mat), abs=1e-12)


def _bank():
    goals = GoalSet(
        (
            Goal("oatmeal", chain(clique("(gather oats)", "(gather salt)"), "(cook oats)")),
            Goal("parfait", chain(clique("(gather oats)", "(gather sugar)"), "(pour oats glass)")),
            Goal("smoothie", chain("(gather sugar)", "(blend blender)")),
        )
    )
    return build_bank(goals)


def test_m_conditioned_uses_only_live_goals() -> None:
    bank = _bank()
    done = bank.vocab.mask(["(gather oats)"])
    # oatmeal: salt 1.0; parfait: sugar 1.0; smoothie: sugar 1.0 (projected)
    agnostic = score(bank, done, None, "tv", History.AGNOSTIC)
    assert agnostic == pytest.approx(2.0)
    belief = np.array([0.5, 0.5, 0.0])
    assert score(bank, done, belief, "tv", History.CONDITIONED) == pytest.approx(1.0)
    assert score(bank, done, belief, "tv", History.CONDITIONED, weighted=True) == pytest.approx(
        0.25
    )
    assert score(bank, done, belief, "count") == pytest.approx(1.0)
    dec = decisive_steps(bank, done, [0, 1])
    assert {d.step for d in dec} == {"(gather salt)", "(gather sugar)"}


def test_cdp_set_and_threshold() -> None:
    assert cdp_set({1: 0.5, 2: 2.0, 3: 1.0}, 1.0) == {2}
    assert default_theta("count", 8) == 4.0
    assert default_theta("tv", 4) == pytest.approx(3.0)


def test_precompute_is_exact_over_the_reachable_done_sets() -> None:
    bank = _bank()
    states = reachable_done_sets(bank, 1000)
    # brute force: every prefix set of every linearization of every goal
    from brute import language

    ref = {0}
    for g in bank.goals:
        for seq in language(g.goal.htn):
            for k in range(1, len(seq) + 1):
                ref.add(bank.vocab.mask(seq[:k]))
    assert states == ref
    table = precompute(bank, "tv", 1.0, 1000, np.random.default_rng(0), 10)
    assert table.exact and set(table.scores) == ref
    for d, m in table.scores.items():
        mat, _ = dist_matrix(bank, d, [0, 1, 2])
        ref_m = sum(direct("tv", mat[i], mat[j]) for i, j in combinations(range(3), 2))
        assert m == pytest.approx(ref_m, abs=1e-12)
    assert reachable_done_sets(bank, 3) is None  # over the limit -> the caller samples
    sampled = precompute(bank, "tv", None, 3, np.random.default_rng(0), 20)
    assert not sampled.exact and set(sampled.scores) <= ref
