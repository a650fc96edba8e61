"""The goal-switching filter (SPEC §11) against brute-force enumeration of its HMM.

The filter ``b⁻(g) = (1-h) b(g) + h sum_{g'!=g} b(g') / (|G|-1)``, then
``b(g) ∝ b⁻(g) pi_g(s | D)``, is the forward recursion of a hidden-Markov model: the
goal is drawn uniformly, before *each* human step it moves to a uniformly drawn other
goal with probability h (any number of times), and the human then takes its current
goal's next step with ``pi_g(s | D)`` under restriction semantics. Robot steps are
exogenous: they change D, carry no evidence and get no switch.

Here the likelihoods come from the brute-force languages of :mod:`brute` (never from
the policy bank), the joint paths (goal sequence, steps) are enumerated generatively,
and the filter must equal the enumerated posterior exactly, in Fractions.

A human who switches *at most once* (the issue's simulator, and ``cdp dataset
--switch-prob``) is a different process; the last tests show where the filter is
exact for it (h = 0, or one human step) and that it is only an approximation after
that.
"""

from __future__ import annotations

from fractions import Fraction
from itertools import product

import numpy as np
import pytest
from brute import language, restricted
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from strategies import networks

from cdp_symbolic.htn.model import Goal, GoalSet, Node, NodeKind, chain
from cdp_symbolic.inference.belief import uniform, update, update_exact
from cdp_symbolic.policies import build_bank

HAZARDS = [Fraction(0), Fraction(1, 10), Fraction(1, 3), Fraction(1, 2), Fraction(1)]


def relabel(n: Node, offset: int) -> Node:
    """``(sK)`` -> ``(s{K+offset})``: goals that overlap in some steps, not all."""
    if n.kind is NodeKind.STEP:
        return Node(NodeKind.STEP, step=f"(s{int(str(n.step)[2:-1]) + offset})")
    return Node(
        n.kind, children=tuple(relabel(c, offset) for c in n.children), interleave=n.interleave
    )


@st.composite
def specs(draw, min_goals: int = 1, max_goals: int = 3, max_steps: int = 3):
    """min_goals..max_goals chain/clique goals of 2 to 2 * max_steps steps each, over a
    shared alphabet and shifted by 0..3, so that goals overlap in some steps, not all."""

    def goal() -> Node:
        a = draw(networks(max_steps=max_steps, choice=False, noninterleave=False))
        b = draw(networks(max_steps=max_steps, choice=False, noninterleave=False))
        kind = draw(st.sampled_from([NodeKind.CHAIN, NodeKind.CLIQUE]))
        return relabel(Node(kind, children=(a, relabel(b, max_steps))), draw(st.integers(0, 3)))

    return [goal() for _ in range(draw(st.integers(min_goals, max_goals)))]


def next_steps(lang: set[tuple[str, ...]], done: frozenset[str]) -> dict[str, Fraction]:
    """pi_g(. | D) by brute force: shares of the restricted language's first steps."""
    r = [s for s in restricted(lang, set(done)) if s]
    out: dict[str, Fraction] = {}
    for s in r:
        out[s[0]] = out.get(s[0], Fraction(0)) + Fraction(1, len(r))
    return out


def transition(n: int, hazard: Fraction, z: int, z2: int) -> Fraction:
    if n == 1:
        return Fraction(1)
    return 1 - hazard if z == z2 else hazard / (n - 1)


def hmm_paths(langs, agents, hazard, vocab):
    """{joint history: [P(history, goal after it = g) for g]}, by walking every path;
    every prefix of the turns is a history too.

    A path is a start goal, then per turn: a robot step (uniform over the steps not
    done: exogenous, the same for every goal) or a goal move (any number of switches)
    followed by that goal's next step. Paths on which the goal has no next step end.
    """
    n = len(langs)
    out: dict[tuple, list[Fraction]] = {}

    def walk(t: int, z: int, done: frozenset[str], hist: tuple, w: Fraction) -> None:
        if hist:
            out.setdefault(hist, [Fraction(0)] * n)[z] += w
        if t == len(agents):
            return
        if agents[t] == "robot":
            free = [s for s in vocab if s not in done]
            for s in free:
                walk(t + 1, z, done | {s}, (*hist, ("robot", s)), w / len(free))
            return
        for z2 in range(n):
            a = transition(n, hazard, z, z2)
            if a:
                for s, p in next_steps(langs[z2], done).items():
                    walk(t + 1, z2, done | {s}, (*hist, ("human", s)), w * a * p)

    for z0 in range(n):
        walk(0, z0, frozenset(), (), Fraction(1, n))
    return out


def sequence_posterior(langs, hist, hazard, max_switches=None):
    """P(goal after hist | hist) by enumerating every goal sequence z_0 .. z_T.

    ``max_switches``: only goal sequences with at most that many changes (None: any).
    """
    n = len(langs)
    human = [(k, s) for k, (a, s) in enumerate(hist) if a == "human"]
    done_before = [frozenset(s for _, s in hist[:k]) for k, _ in human]
    lik = [
        [next_steps(lang, d).get(s, Fraction(0)) for lang in langs]
        for (_, s), d in zip(human, done_before, strict=True)
    ]
    post = [Fraction(0)] * n
    for zs in product(range(n), repeat=len(human) + 1):
        changes = sum(a != b for a, b in zip(zs, zs[1:], strict=False))
        if max_switches is not None and changes > max_switches:
            continue
        if max_switches is None:
            w = Fraction(1, n)
            for t in range(len(human)):
                w *= transition(n, hazard, zs[t], zs[t + 1]) * lik[t][zs[t + 1]]
        else:
            w = Fraction(1, n) * _at_most(n, hazard, zs, max_switches)
            for t in range(len(human)):
                w *= lik[t][zs[t + 1]]
        post[zs[-1]] += w
    z = sum(post)
    return [p / z for p in post] if z else None


def _at_most(n: int, hazard: Fraction, zs: tuple[int, ...], k: int) -> Fraction:
    """P(goal sequence) for a human who switches with probability h per step while it
    has switched fewer than k times, and never after."""
    w, used = Fraction(1), 0
    for a, b in zip(zs, zs[1:], strict=False):
        if used >= k:
            w *= 1 if a == b else 0
        else:
            w *= transition(n, hazard, a, b)
        used += a != b
    return w


def run_filter(bank, hist, hazard):
    exact = [Fraction(1, len(bank))] * len(bank)
    belief = uniform(bank)
    done, bad = 0, False
    for agent, step in hist:
        bit = bank.vocab.index[step]
        if agent == "human":
            exact, flag = update_exact(bank, exact, bit, done, hazard=hazard)
            res = update(bank, belief, bit, done, hazard=float(hazard))
            belief, bad = res.belief, bad or flag or res.inconsistent
        done |= 1 << bit
    return exact, belief, bad


def _bank(nets):
    return build_bank(GoalSet(tuple(Goal(f"g{i}", n) for i, n in enumerate(nets))))


def _check_all_histories(nets, agents, hazard) -> tuple[int, int]:
    """Every history with these turns: the filter is the enumerated posterior. Returns
    how many histories were checked, and how many have a human step after a robot's."""
    bank = _bank(nets)
    langs = [language(n) for n in nets]
    joint = hmm_paths(langs, agents, hazard, bank.vocab.steps)
    for hist, mass in joint.items():
        z = sum(mass)
        if not z:
            continue
        ref = [m / z for m in mass]
        exact, belief, bad = run_filter(bank, hist, hazard)
        assert exact == ref, hist
        assert not bad, hist  # a reachable history never hits the all-zero branch
        assert np.max(np.abs(belief - np.array([float(x) for x in ref]))) < 1e-12
    after_robot = sum(any(a == "robot" for a, _ in h[:-1]) and h[-1][0] == "human" for h in joint)
    return len(joint), after_robot


@settings(max_examples=40, deadline=None)
@given(specs(), st.sampled_from(HAZARDS), st.integers(1, 4))
def test_filter_is_the_hmm_posterior_on_every_solo_history(nets, hazard, horizon) -> None:
    checked, _ = _check_all_histories(nets, ["human"] * horizon, hazard)
    assert checked >= min(horizon, 2)  # every goal has two steps or more


@settings(max_examples=40, deadline=None)
@given(
    specs(max_steps=2),
    st.sampled_from(HAZARDS),
    st.lists(st.sampled_from(["human", "robot"]), min_size=0, max_size=2),
)
def test_filter_is_the_hmm_posterior_with_robot_steps_interleaved(nets, hazard, turns) -> None:
    # a robot turn, then human turns after it (robot steps change D only)
    _, after_robot = _check_all_histories(
        nets, ["human", *turns, "robot", "human", "human"], hazard
    )
    assume(after_robot > 0)


def sample_switching_history(nets, hazard, agents, rng):
    """One joint history from the HMM (any number of switches), cut where it cannot go on."""
    langs = [language(n) for n in nets]
    vocab = sorted({s for lang in langs for seq in lang for s in seq})
    n, z, done, hist = len(nets), int(rng.integers(len(nets))), frozenset(), []
    for agent in agents:
        if agent == "robot":
            free = [s for s in vocab if s not in done]
            if not free:
                break
            s = free[int(rng.integers(len(free)))]
        else:
            if n > 1 and rng.random() < float(hazard):
                z = [g for g in range(n) if g != z][int(rng.integers(n - 1))]
            dist = next_steps(langs[z], done)
            if not dist:
                break
            options = sorted(dist)
            s = options[int(rng.choice(len(options), p=[float(dist[o]) for o in options]))]
        hist.append((agent, s))
        done |= {s}
    return tuple(hist)


@settings(max_examples=30, deadline=None)
@given(specs(min_goals=2), st.sampled_from(HAZARDS[1:4]), st.integers(0, 2**31 - 1), st.booleans())
def test_filter_equals_goal_sequence_enumeration_up_to_six_steps(nets, hazard, seed, robot) -> None:
    rng = np.random.default_rng(seed)
    agents = (
        ["human", "robot", "human", "human", "robot", "human", "human", "human"]
        if robot
        else ["human"] * 6
    )
    hist = sample_switching_history(nets, hazard, agents, rng)
    # every goal has two steps or more; the robot may finish some of them
    assert sum(a == "human" for a, _ in hist) >= (1 if robot else 2)
    langs = [language(n) for n in nets]
    ref = sequence_posterior(langs, hist, hazard)
    exact, belief, bad = run_filter(_bank(nets), hist, hazard)
    assert ref is not None and exact == ref and not bad
    assert np.max(np.abs(belief - np.array([float(x) for x in ref]))) < 1e-12


def test_the_generative_enumeration_reaches_switched_histories() -> None:
    # a = x then y, b = w then v: "x, w" needs a switch; h = 0 never produces it
    a, b = chain("(x)", "(y)"), chain("(w)", "(v)")
    langs = [language(a), language(b)]
    vocab = ("(v)", "(w)", "(x)", "(y)")
    hist = (("human", "(x)"), ("human", "(w)"))
    assert hist not in hmm_paths(langs, ["human"] * 2, Fraction(0), vocab)
    mass = hmm_paths(langs, ["human"] * 2, Fraction(1, 10), vocab)[hist]
    # start a (1/2), take x (1), switch (1/10), take w (1): all the mass ends in b
    assert mass == [0, Fraction(1, 20)]
    exact, _, bad = run_filter(_bank([a, b]), hist, Fraction(1, 10))
    assert exact == [0, 1] and not bad


# -- the at-most-one-switch human: where the filter is exact, and where it is not ------

ONE_SWITCH = [chain("(x)", "(y)", "(z)"), chain("(y)", "(x)", "(z)"), chain("(x)", "(w)")]


@pytest.mark.parametrize("hazard", [Fraction(1, 10), Fraction(1, 3)])
def test_at_most_one_switch_is_exact_for_one_human_step_only(hazard) -> None:
    langs = [language(n) for n in ONE_SWITCH]
    bank = _bank(ONE_SWITCH)
    one_step = (("human", "(x)"),)
    assert (
        sequence_posterior(langs, one_step, hazard, max_switches=1)
        == run_filter(bank, one_step, hazard)[0]
    )
    # after two human steps a second switch is possible under the HMM, not for this
    # human: x then y is g0's plan, or g2 -> g1 ... the two posteriors differ
    hist = (("human", "(x)"), ("human", "(y)"), ("human", "(z)"))
    one = sequence_posterior(langs, hist, hazard, max_switches=1)
    hmm = sequence_posterior(langs, hist, hazard)
    assert hmm == run_filter(bank, hist, hazard)[0]
    assert one != hmm
    gap = max(abs(float(p - q)) for p, q in zip(one, hmm, strict=True))
    assert 0 < gap < float(hazard)  # an approximation of order h, not an unrelated law


def test_at_most_one_switch_and_the_filter_agree_at_zero_hazard() -> None:
    langs = [language(n) for n in ONE_SWITCH]
    hist = (("human", "(x)"), ("human", "(y)"), ("human", "(z)"))
    zero = Fraction(0)
    assert (
        sequence_posterior(langs, hist, zero, max_switches=1)
        == sequence_posterior(langs, hist, zero)
        == run_filter(_bank(ONE_SWITCH), hist, zero)[0]
    )


# -- datasets of a human who changes their mind (cdp dataset --switch-prob) ------------


def _switching_sample(bank, p, k, n, seed):
    from cdp_symbolic.learning.sampler import switching_batch

    rng = np.random.default_rng(seed)
    parts = [switching_batch(bank, gi, rng, n, len(bank.vocab), p, k) for gi in range(len(bank))]
    return parts


@pytest.mark.parametrize("name", ["kitchen", "furniture"])
def test_switching_posteriors_are_the_exact_filter(name, request) -> None:
    from cdp_symbolic.learning.posterior import PosteriorEngine

    bank = request.getfixturevalue(name).bank
    h = 0.3
    engine = PosteriorEngine(bank)
    worst = 0.0
    for seqs, lens, _ in _switching_sample(bank, h, 2, 2, seed=11):
        post = engine.switching_posteriors(seqs, lens, h)
        for i in range(len(seqs)):
            exact, done = [Fraction(1, len(bank))] * len(bank), 0
            for t in range(int(lens[i])):
                bit = int(seqs[i, t])
                exact, _ = update_exact(bank, exact, bit, done, hazard=Fraction(h))
                done |= 1 << bit
                worst = max(worst, float(np.max(np.abs(post[i, t] - [float(e) for e in exact]))))
            # past the length the last belief repeats
            assert (post[i, lens[i] :] == post[i, lens[i] - 1]).all()
    assert worst < 1e-12


@pytest.mark.parametrize("name", ["kitchen", "furniture"])
def test_the_switching_human_follows_its_current_goal(name, request) -> None:
    from cdp_symbolic.learning.sampler import completable

    bank = request.getfixturevalue(name).bank
    seen_switch = 0
    for gi, (seqs, lens, switches) in enumerate(_switching_sample(bank, 0.2, 2, 5, seed=3)):
        for row, n, sw in zip(seqs.tolist(), lens.tolist(), switches, strict=True):
            assert len(sw) <= 2 and [k for k, _ in sw] == sorted(k for k, _ in sw)
            at = dict(sw)
            z, done = gi, 0
            for t, bit in enumerate(row[:n]):
                if t in at:
                    assert at[t] != z and completable(bank.goals[at[t]], done)
                    z = at[t]
                    seen_switch += 1
                assert bank.goals[z].pi_exact(bit, done) > 0  # z's next step, under D
                done |= 1 << bit
            assert bank.goals[z].is_complete(done)  # ends when the current goal is done
            assert len(set(row[:n])) == n
    assert seen_switch > 0


def _process_law(bank, start, p, k):
    """{(steps, switches): probability} of the switching human, by enumeration; a goal
    it may switch to is one not complete yet (chain/clique goals can always absorb D)."""

    def completable(goal, done):
        return not goal.is_complete(done)

    law: dict[tuple, Fraction] = {}

    def turn(z, done, steps, sw, w):
        if bank.goals[z].is_complete(done):
            key = (tuple(steps), tuple(sw))
            law[key] = law.get(key, Fraction(0)) + w
            return
        stay = Fraction(1)
        if len(sw) < k:
            others = [g for g in range(len(bank)) if g != z and completable(bank.goals[g], done)]
            if others:
                stay = 1 - p
                for g in others:
                    act(g, done, steps, [*sw, (len(steps), g)], w * p / len(others))
        act(z, done, steps, sw, w * stay)

    def act(z, done, steps, sw, w):
        for b in bank.goals[z].enabled(done):
            turn(z, done | (1 << b), [*steps, b], sw, w * bank.goals[z].pi_exact(b, done))

    turn(start, 0, [], [], Fraction(1))
    return law


def test_the_switching_human_has_the_stated_law() -> None:
    from cdp_symbolic.learning.sampler import sample_switching

    goals = GoalSet(
        (
            Goal("a", chain("(x)", "(y)", "(z)")),
            Goal(
                "b",
                Node(
                    NodeKind.CLIQUE,
                    children=(Node(NodeKind.STEP, step="(y)"), Node(NodeKind.STEP, step="(w)")),
                ),
            ),
            Goal("c", chain("(w)", "(x)")),
            Goal("d", chain("(x)")),
        )
    )  # complete after x: never switched to then
    bank = build_bank(goals)
    p, n = Fraction(2, 5), 6000
    law = _process_law(bank, 0, p, 1)
    assert sum(law.values()) == 1
    rng = np.random.default_rng(0)
    counts: dict[tuple, int] = {}
    for _ in range(n):
        steps, sw = sample_switching(bank, 0, rng, float(p), 1)
        key = (tuple(steps), tuple(sw))
        assert key in law
        counts[key] = counts.get(key, 0) + 1
    for key, prob in law.items():
        q = float(prob)
        assert abs(counts.get(key, 0) / n - q) < 4.5 * (q * (1 - q) / n) ** 0.5 + 1e-3, key


GOLDEN = {  # `cdp dataset DOMAIN --per-goal 40 --seed 5` before --switch-prob existed (6b51018)
    "kitchen": {
        "train.jsonl": "0a1af040c13b7edb8dd63237864ff86b6bc1b3e6a1df53c009408dd47fb2590b",
        "val.jsonl": "d5e02b37c23e997876b648a21130f877bd956f7aab7c240c330a5e4e29dd62a3",
    },
    "furniture": {
        "train.jsonl": "e625c08cd730b68a773d54c0e9265bc26f4bf36339936d2f883678e77ef853fc",
        "val.jsonl": "cff253c4fc2ec007c85d8468076ab99c6c29a44b51598d25920d255250e321fc",
    },
}
CARD_KEYS = [
    "format",
    "file_format",
    "domain",
    "domain_hash",
    "seed",
    "per_goal",
    "val_fraction",
    "split",
    "files",
    "counts",
    "mean_length",
    "goals",
    "vocab",
    "schema",
    "posterior_digits",
    "workers",
    "seconds",
]


@pytest.mark.parametrize("name", ["kitchen", "furniture"])
def test_zero_switch_prob_gives_todays_bytes(name, request, tmp_path) -> None:
    import hashlib

    from cdp_symbolic.learning import build_dataset, domain_hash

    dom = request.getfixturevalue(name)
    card = build_dataset(
        dom.bank,
        tmp_path / "d",
        per_goal=40,
        seed=5,
        domain=dom.name,
        domain_hash=domain_hash(dom),
        switch_prob=0.0,
        max_switches=3,
    )
    for f, digest in GOLDEN[name].items():
        assert hashlib.sha256((tmp_path / "d" / f).read_bytes()).hexdigest() == digest
    assert list(card) == CARD_KEYS


def test_switching_dataset_train_and_eval_predictor(tmp_path, capsys, root, furniture) -> None:
    import json

    from cdp_symbolic.cli import _run
    from cdp_symbolic.learning import read_split

    dom = str(root / "domains" / "furniture")
    data, model = tmp_path / "data", tmp_path / "ngram"
    assert (
        _run(
            [
                "dataset",
                dom,
                "--per-goal",
                "60",
                "--seed",
                "2",
                "--out",
                str(data),
                "--switch-prob",
                "0.2",
                "--max-switches",
                "2",
                "--json",
            ],
            None,
        )
        == 0
    )
    card = json.loads(capsys.readouterr().out)
    sw = card["switches"]
    assert sw["switch_prob"] == sw["hazard"] == 0.2 and sw["max_switches"] == 2
    assert 0 < sw["sequences_with_a_switch"] <= sw["total"] <= 2 * 180
    bank = furniture.bank
    records = [json.loads(line) for line in (data / "train.jsonl").read_text().splitlines()]
    assert sum(len(r["switches"]) for r in records) > 0
    for r in records[:40]:
        final = r["switches"][-1][1] if r["switches"] else r["start_goal"]
        assert r["goal"] == final and len(r["switches"]) <= 2
        exact, done = [Fraction(1, len(bank))] * len(bank), 0
        for step, row in zip(r["steps"], r["posteriors"], strict=True):
            bit = bank.vocab.index[step]
            exact, _ = update_exact(bank, exact, bit, done, hazard=Fraction(0.2))
            done |= 1 << bit
            np.testing.assert_allclose(row, [float(e) for e in exact], rtol=1e-7, atol=1e-12)
    assert len(read_split(data, "val")) == card["counts"]["val"]
    assert (
        _run(["train", dom, "--data", str(data), "--model", "ngram", "--out", str(model)], None)
        == 0
    )
    capsys.readouterr()
    assert (
        _run(
            [
                "eval-predictor",
                dom,
                "--data",
                str(data),
                "--model",
                str(model),
                "--no-plot",
                "--json",
            ],
            None,
        )
        == 0
    )
    res = json.loads(capsys.readouterr().out)
    assert res["prefixes"] == card["counts"]["val_prefixes"]
    assert 0.0 <= res["kl_to_bayes"] and 0.0 <= res["agreement_with_bayes_top1"] <= 1.0


def test_switching_refuses_parquet(furniture, tmp_path) -> None:
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.learning import Format, build_dataset

    with pytest.raises(CdpInputError, match="JSONL only"):
        build_dataset(
            furniture.bank,
            tmp_path / "d",
            per_goal=2,
            seed=0,
            domain="f",
            domain_hash="x",
            fmt=Format.PARQUET,
            switch_prob=0.1,
        )
    assert not (tmp_path / "d").exists()
