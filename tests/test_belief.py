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
                lik.append(
                    Fraction(sum(1 for s in r if s[0] == step), len(r)) if r else Fraction(0)
                )
            new = [p * q for p, q in zip(post, lik, strict=True)]
            z = sum(new)
            post = [x / z for x in new] if z else post
        done.add(step)
    return post


@settings(max_examples=80, deadline=None)
@given(
    st.lists(networks(max_steps=5, choice=False, noninterleave=False), min_size=2, max_size=4),
    st.integers(0, 2**31 - 1),
)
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


# -- the goal-switching prior (SPEC §11) ------------------------------------------------


def _old_update(bank, belief, bit, done):
    """Today's filter, written out: b <- lik * b / Z (the belief kept when Z = 0)."""
    lik = bank.likelihood(bit, done)
    post = lik * belief
    z = post.sum()
    return belief.copy() if not z > 0.0 else post / z


def test_zero_hazard_is_the_one_goal_filter_bit_for_bit(kitchen) -> None:
    from cdp_symbolic.policies.sampling import sample_sequence as draw

    bank = kitchen.bank
    rng = np.random.default_rng(4)
    for _ in range(20):
        g = bank.goals[int(rng.integers(len(bank)))]
        seq = draw(g, rng)
        # a foreign step now and then: the all-zero branch is taken too
        seq = [int(rng.integers(len(bank.vocab))) if rng.random() < 0.1 else b for b in seq]
        new, old, exact_new, exact_old = uniform(bank), uniform(bank), None, None
        exact_new = exact_old = [Fraction(1, len(bank))] * len(bank)
        done = 0
        for bit in seq:
            if (done >> bit) & 1:
                continue
            new = update(bank, new, bit, done, hazard=0.0).belief
            old = _old_update(bank, old, bit, done)
            assert new.tobytes() == old.tobytes()
            exact_new, _ = update_exact(bank, exact_new, bit, done, hazard=Fraction(0))
            exact_old, _ = update_exact(bank, exact_old, bit, done)
            assert exact_new == exact_old
            done |= 1 << bit


def test_one_goal_switch_prior_is_the_identity() -> None:
    from cdp_symbolic.inference.belief import switch_prior, switch_prior_exact

    bank = build_bank(GoalSet((Goal("a", chain("(x)", "(y)")),)))
    b = uniform(bank)
    assert switch_prior(b, 0.7).tobytes() == b.tobytes()
    assert switch_prior_exact([Fraction(1)], Fraction(7, 10)) == [Fraction(1)]
    res = update(bank, b, bank.vocab.index["(x)"], 0, hazard=0.7)
    assert res.belief.tolist() == [1.0] and not res.inconsistent


def test_a_switch_revives_a_goal_that_had_likelihood_zero() -> None:
    # the human starts on a (x), then changes their mind to b (w): without a hazard every
    # goal gets likelihood 0 at w; with one, b takes the whole mass
    goals = GoalSet((Goal("a", chain("(x)", "(y)")), Goal("b", chain("(w)", "(v)"))))
    bank = build_bank(goals)
    x, w = bank.vocab.index["(x)"], bank.vocab.index["(w)"]
    done = 1 << x
    b0 = update(bank, uniform(bank), x, 0).belief
    assert b0.tolist() == [1.0, 0.0]
    assert update(bank, b0, w, done).inconsistent
    res = update(bank, b0, w, done, hazard=0.1)
    assert not res.inconsistent and res.belief.tolist() == [0.0, 1.0]
    exact, bad = update_exact(bank, [Fraction(1), Fraction(0)], w, done, hazard=Fraction(1, 10))
    assert not bad and exact == [0, 1]


@settings(max_examples=60, deadline=None)
@given(
    st.lists(networks(max_steps=4), min_size=2, max_size=4),
    st.integers(0, 2**31 - 1),
    st.floats(1e-6, 1 - 1e-6),
)
def test_with_a_hazard_only_a_step_no_goal_can_take_is_inconsistent(nets, seed, h) -> None:
    goals = GoalSet(tuple(Goal(f"g{i}", n) for i, n in enumerate(nets)))
    bank = build_bank(goals, ["(extra)"])
    rng = np.random.default_rng(seed)
    belief, done = uniform(bank), 0
    for bit in rng.permutation(len(bank.vocab)).tolist():
        lik = bank.likelihood(bit, done)
        res = update(bank, belief, bit, done, hazard=h)
        assert res.inconsistent == (not lik.any())
        assert np.all(np.isfinite(res.belief)) and res.belief.sum() == pytest.approx(1.0)
        belief = res.belief
        # b⁻ > 0 for every goal, so every goal that can take the next step keeps mass
        assert np.all(belief[lik > 0] > 0.0)
        done |= 1 << bit


def test_tracker_keeps_its_hazard_when_copied(kitchen) -> None:
    from cdp_symbolic.inference import Tracker

    tr = Tracker(kitchen.task, kitchen.bank, hazard=0.25)
    assert tr.copy().hazard == 0.25


def _cli(capsys, argv):
    from cdp_symbolic.cli import _run

    code = _run(argv, None)
    cap = capsys.readouterr()
    assert code == 0, cap.err
    return cap.out


# a parfait start (oats, spoon, sugar), then the human changes their mind to a smoothie
SWITCH_HISTORY = (
    "human:(gather oats), robot:(gather glass), human:(gather eating_spoon), "
    "robot:(gather measuring_cup), human:(gather sugar), robot:(gather yogurt), "
    "human:(collect_water measuring_cup), robot:(gather strawberries), "
    "human:(gather blueberries), robot:(gather kale), human:(pour water blender)"
)


@pytest.mark.parametrize("as_json", [True, False])
def test_cli_zero_hazard_prints_what_no_flag_prints(capsys, root, as_json) -> None:
    argv = ["belief", str(root / "domains" / "kitchen"), "--history", SWITCH_HISTORY] + (
        ["--json"] if as_json else []
    )
    assert _cli(capsys, argv) == _cli(capsys, [*argv, "--hazard", "0"])


def test_cli_hazard_agrees_with_the_exact_filter(capsys, root, kitchen) -> None:
    import json

    from cdp_symbolic.inference import parse_history

    out = json.loads(
        _cli(
            capsys,
            [
                "belief",
                str(root / "domains" / "kitchen"),
                "--history",
                SWITCH_HISTORY,
                "--hazard",
                "0.1",
                "--json",
            ],
        )
    )
    bank = kitchen.bank
    exact, done, bad = [Fraction(1, len(bank))] * len(bank), 0, 0
    for t in parse_history(SWITCH_HISTORY):
        bit = bank.vocab.index[t.step]
        if t.agent == "human":
            exact, flag = update_exact(bank, exact, bit, done, hazard=Fraction(0.1))
            bad += flag
        done |= 1 << bit
    assert out["hazard"] == 0.1 and out["inconsistent_updates"] == bad == 0
    # the JSON lists the goals with b > 0: those that can take the last step
    assert set(out["belief"]) == {n for n, e in zip(bank.names, exact, strict=True) if e > 0}
    diff = max(
        abs(out["belief"].get(n, 0.0) - float(e)) for n, e in zip(bank.names, exact, strict=True)
    )
    assert diff < 1e-12
    # the filter follows the change of mind; without a hazard it cannot (belief kept)
    assert max(out["belief"], key=out["belief"].get) == "Berry Smoothie"
    stuck = json.loads(
        _cli(
            capsys,
            ["belief", str(root / "domains" / "kitchen"), "--history", SWITCH_HISTORY, "--json"],
        )
    )
    assert stuck["inconsistent_updates"] == 2
    assert all(g.endswith("Parfait") for g in stuck["belief"])
