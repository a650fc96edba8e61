"""Policy-bank counts, distributions, sampler and enumeration vs brute force."""

from __future__ import annotations

from collections import Counter
from fractions import Fraction
from itertools import combinations

import numpy as np
import pytest
from brute import completions, language, restricted
from hypothesis import given, settings
from strategies import networks

from cdp_symbolic.htn.model import Goal, GoalSet, Node, chain, choice, clique
from cdp_symbolic.policies import build_bank, enumerate_sequences, randbelow, sample_sequence


def bank_of(net: Node):
    return build_bank(GoalSet((Goal("g", net),)))["g"]


# A registry of small specs with known answers (hand-computed).
KNOWN = [
    (chain("(a)", "(b)", "(c)"), 1),
    (clique("(a)", "(b)", "(c)"), 6),
    (clique(chain("(a)", "(b)"), chain("(c)", "(d)")), 6),  # C(4,2)
    (clique(chain("(a)", "(b)"), chain("(c)", "(d)"), interleave=False), 2),
    (choice(chain("(a)", "(b)"), clique("(c)", "(d)", "(e)")), 7),
    (chain(clique("(a)", "(b)"), clique("(c)", "(d)", "(e)")), 12),
    (clique(choice("(a)", chain("(b)", "(c)")), "(d)"), 2 + 3),
]


@pytest.mark.parametrize(("net", "count"), KNOWN)
def test_known_counts(net: Node, count: int) -> None:
    bank = bank_of(net)
    assert bank.num_policies == count == len(language(net))


def _names(bank, seq):
    return tuple(bank.vocab.steps[b] for b in seq)


@settings(max_examples=150, deadline=None)
@given(networks())
def test_counts_and_distributions_match_brute_force(net: Node) -> None:
    bank = bank_of(net)
    lang = language(net)
    assert bank.num_policies == len(lang)
    idx = bank.vocab.index
    prefixes = {s[:k] for s in lang for k in range(len(s))}
    for prefix in prefixes:
        done = bank.vocab.mask(prefix)
        total = completions(lang, prefix)
        assert bank.count(done) == total
        nxt = Counter(s[len(prefix)] for s in lang if s[: len(prefix)] == prefix)
        assert {bank.vocab.steps[b] for b in bank.enabled(done)} == set(nxt)
        dist = bank.distribution(done)
        assert sum(dist.values()) == pytest.approx(1.0, abs=1e-12)
        for step, c in nxt.items():
            assert abs(dist[idx[step]] - c / total) < 1e-12
            assert bank.pi_exact(idx[step], done) == Fraction(c, total)
            assert abs(bank.pi(idx[step], done) - c / total) < 1e-12


@settings(max_examples=100, deadline=None)
@given(networks(choice=False, noninterleave=False))
def test_out_of_order_done_sets_use_restriction(net: Node) -> None:
    """Robot steps done early: C_g(D) counts the order restricted to the rest."""
    bank = bank_of(net)
    lang = language(net)
    steps = sorted({x for s in lang for x in s})
    for k in range(len(steps) + 1):
        for done in combinations(steps, k):
            r = restricted(lang, set(done))
            mask = bank.vocab.mask(done)
            assert bank.count(mask) == len(r)
            dist = bank.distribution(mask)
            for step in {s[0] for s in r if s}:
                share = sum(1 for s in r if s and s[0] == step) / len(r)
                assert abs(dist[bank.vocab.index[step]] - share) < 1e-12


@settings(max_examples=60, deadline=None)
@given(networks())
def test_enumeration_is_the_language(net: Node) -> None:
    bank = bank_of(net)
    got = [_names(bank, s) for s in enumerate_sequences(bank)]
    assert len(got) == len(set(got))
    assert set(got) == language(net)
    assert len(list(enumerate_sequences(bank, limit=2))) == min(2, len(got))


@pytest.mark.parametrize(
    "net",
    [
        clique(chain("(a)", "(b)"), "(c)", chain("(d)", "(e)")),  # structural sampler
        clique(choice("(a)", chain("(b)", "(c)")), "(d)", "(e)"),  # exact sequential sampler
        clique(chain("(a)", "(b)"), "(c)", chain("(d)", "(e)"), interleave=False),
    ],
)
def test_sampler_is_uniform(net: Node) -> None:
    """Chi-square goodness of fit against the uniform law on the bank."""
    from scipy.stats import chisquare

    bank = bank_of(net)
    lang = sorted(language(net))
    rng = np.random.default_rng(7)
    n = 400 * len(lang)
    counts = Counter(_names(bank, sample_sequence(bank, rng)) for _ in range(n))
    assert set(counts) <= set(lang)
    observed = [counts[s] for s in lang]
    assert chisquare(observed).pvalue > 1e-3


def test_sampler_same_seed_same_sequences() -> None:
    bank = bank_of(clique(chain("(a)", "(b)"), "(c)", "(d)"))
    a = [sample_sequence(bank, np.random.default_rng(3)) for _ in range(5)]
    b = [sample_sequence(bank, np.random.default_rng(3)) for _ in range(5)]
    assert a == b


def test_randbelow_big_ints_in_range() -> None:
    rng = np.random.default_rng(0)
    n = 10**40 + 7
    draws = [randbelow(rng, n) for _ in range(200)]
    assert all(0 <= d < n for d in draws)
    assert max(draws) > n // 2  # not stuck in the low bits


def test_astronomical_count_is_exact() -> None:
    net = clique(*[chain(f"(a{i})", f"(b{i})", f"(c{i})") for i in range(12)])
    bank = bank_of(net)
    from math import factorial

    assert bank.num_policies == factorial(36) // (factorial(3) ** 12)
