"""The Bayes filter against brute-force enumeration of the policy banks (SPEC §3)."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from brute import language, restricted
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import networks

from cdp_symbolic.htn.model import Goal, GoalSet, chain, clique
from cdp_symbolic.inference.belief import uniform, update, update_exact
from cdp_symbolic.policies import build_bank, sample_sequence


def brute_posterior(langs, turns):
    """b(g) ∝ prod over human turns of (share of g's restricted language starting with s)."""
    post = [Fraction(1, len(langs))] * len(langs)
    done: set[str] = set()
    for agent, step in turns:
        if agent == "human":
            lik = []
            for lang in langs:
                r = restricted(lang, done)
                r = {s for s in r if s}
                lik.append(Fraction(sum(1 for s in r if s[0] == step), len(r)) if r else
                           Fraction(0))
            new = [p * q for p, q in zip(post, lik, strict=True)]
            z = sum(new)
            post = [x / z for x in new] if z else post
        done.add(step)
    return post


@settings(max_examples=80, deadline=None)
@given(st.lists(networks(max_steps=5, choice=False, noninterleave=False), min_size=2,
                max_size=4), st.integers(0, 2**31 - 1))
def test_belief_matches_brute_force_on_joint_histories(nets, seed) -> None:
    goals = GoalSet(tuple(Goal(f"g{i}", n) for i, n in enumerate(nets)))
    bank = build_bank(goals)
    langs = [language(n) for n in nets]
    rng = np.random.default_rng(seed)
    true = int(rng.integers(len(nets)))
    seq = [bank.vocab.steps[b] for b in sample_sequence(bank.goals[true], rng)]
    # the robot does some of the steps (possibly early, out of the human's order)
    turns = [("robot" if rng.random() < 0.3 else "human", s) for s in seq]
    belief, exact = uniform(bank), [Fraction(1, len(bank))] * len(bank)
    done = 0
    for agent, step in turns:
        bit = bank.vocab.index[step]
        if agent == "human":
            belief = update(bank, belief, bit, done).belief
            exact, _ = update_exact(bank, exact, bit, done)
        done |= 1 << bit
    ref = brute_posterior(langs, turns)
    assert exact == ref
    assert np.max(np.abs(belief - np.array([float(x) for x in ref]))) < 1e-12


def test_all_zero_likelihood_keeps_a_defined_belief() -> None:
    goals = GoalSet((Goal("a", chain("(x)", "(y)")), Goal("b", chain("(y)", "(x)"))))
    bank = build_bank(goals, ["(z)"])
    b0 = uniform(bank)
    res = update(bank, b0, bank.vocab.index["(z)"], 0)
    assert res.inconsistent
    assert np.all(np.isfinite(res.belief)) and res.belief.sum() == pytest.approx(1.0)
    exact, bad = update_exact(bank, [Fraction(1, 2)] * 2, bank.vocab.index["(z)"], 0)
    assert bad and exact == [Fraction(1, 2)] * 2


def test_epsilon_noise_keeps_every_goal_alive() -> None:
    goals = GoalSet((Goal("a", chain("(x)", "(y)")), Goal("b", clique("(y)", "(w)"))))
    bank = build_bank(goals)
    res = update(bank, uniform(bank), bank.vocab.index["(x)"], 0, epsilon=0.1, n_applicable=3)
    assert not res.inconsistent
    # a: 0.9 * 1 + 0.1/3 ; b: 0.9 * 0 + 0.1/3
    a, b = 0.9 + 0.1 / 3, 0.1 / 3
    assert res.belief == pytest.approx([a / (a + b), b / (a + b)], abs=1e-12)


def test_robot_steps_are_not_evidence() -> None:
    goals = GoalSet((Goal("a", clique("(x)", "(y)")), Goal("b", chain("(x)", "(w)"))))
    bank = build_bank(goals)
    belief = uniform(bank)
    # the robot did (x): only the done-set changes; then the human's (y) is evidence
    done = 1 << bank.vocab.index["(x)"]
    post = update(bank, belief, bank.vocab.index["(y)"], done).belief
    assert post == pytest.approx([1.0, 0.0])
