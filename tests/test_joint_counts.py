"""C_g(D) and pi_g(. | D) at done-sets that robot steps reach (SPEC §2), against
brute-force enumeration of the distinct completions (tests/brute.py).

D records who did each step: random specs with choices and non-interleaving cliques,
random done-sets, each step done by the human or the robot at random.
"""

from __future__ import annotations

from collections import Counter
from fractions import Fraction

import numpy as np
import pytest
from brute import joint_completions, language
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import networks

from cdp_symbolic.htn.model import Goal, GoalSet, Node, chain, choice, clique
from cdp_symbolic.inference.belief import uniform, update, update_exact
from cdp_symbolic.policies import build_bank


def bank_of(net: Node):
    return build_bank(GoalSet((Goal("g", net),)))["g"]


def check_against_brute(g, net: Node, done: set[str], human: set[str]) -> None:
    """Every count and distribution of ``g`` at (done, human) equals the enumeration."""
    vocab = g.vocab
    d, h = vocab.mask(done), vocab.mask(human)
    is_done, words = joint_completions(net, done, human)
    assert g.is_complete(d) == is_done
    total, firsts = g.next_counts(d, h)
    want = Counter(w[0] for w in words if w)
    assert total == len(words)
    assert {vocab.steps[b]: k for b, k in firsts.items()} == dict(want)
    assert g.count(d, h) == len(words)
    if not is_done and total:
        assert sum(firsts.values()) == total  # sums to 1 by construction
    dist = g.distribution(d, h)
    assert {vocab.steps[b] for b in dist} == set(want)
    assert {vocab.steps[b] for b in g.enabled(d, h)} == set(want)
    for step in sorted(set(net.steps()) - done):
        bit = vocab.index[step]
        share = Fraction(want.get(step, 0), len(words)) if want else Fraction(0)
        assert g.pi_exact(bit, d, h) == share
        assert abs(g.pi(bit, d, h) - float(share)) < 1e-12
        if want:
            assert abs(dist.get(bit, 0.0) - float(share)) < 1e-12
    if words and not is_done:
        assert g.remaining(d, h) == min(len(w) for w in words)


@st.composite
def joint_done_sets(draw, steps: tuple[str, ...]):
    """A done-set over ``steps`` with each step's doer: (done, human)."""
    who = draw(st.lists(st.sampled_from("-hr"), min_size=len(steps), max_size=len(steps)))
    done = {s for s, w in zip(steps, who, strict=True) if w != "-"}
    return done, {s for s, w in zip(steps, who, strict=True) if w == "h"}


@settings(max_examples=250, deadline=None)
@given(networks(max_steps=7), st.data())
def test_joint_counts_match_brute_force(net: Node, data) -> None:
    g = bank_of(net)
    steps = net.steps()
    for _ in range(6):
        done, human = data.draw(joint_done_sets(steps))
        check_against_brute(g, net, done, human)


@settings(max_examples=40, deadline=None)
@given(networks(max_steps=5))
def test_every_joint_done_set_of_small_specs(net: Node) -> None:
    """All 3^n (done, who) assignments of a small spec."""
    g = bank_of(net)
    steps = net.steps()
    for code in range(3 ** len(steps)):
        done, human = set(), set()
        for s in steps:
            code, w = divmod(code, 3)
            if w:
                done.add(s)
            if w == 2:
                human.add(s)
        check_against_brute(g, net, done, human)


@settings(max_examples=150, deadline=None)
@given(networks(max_steps=7))
def test_human_only_prefixes_keep_the_prefix_counts(net: Node) -> None:
    """A human-only history: each completion is one policy of P_g with prefix D, and
    pi_g(s | D) = C_g(D + s) / C_g(D) (with or without ``human`` given)."""
    g = bank_of(net)
    lang = language(net)
    for prefix in {s[:k] for s in lang for k in range(len(s) + 1)}:
        d = g.vocab.mask(prefix)
        total = sum(1 for s in lang if s[: len(prefix)] == prefix)
        assert g.count(d) == g.count(d, d) == total
        _, firsts = g.next_counts(d, d)
        for b, k in firsts.items():
            assert k == g.count(d | (1 << b))


# -- explicit cases ---------------------------------------------------------------------
NESTED = clique(clique("(a)", "(b)", "(c)", interleave=False), chain("(d)", "(e)", "(f)"))
NESTED_NI = clique(
    clique("(a)", "(b)", "(c)", interleave=False), chain("(d)", "(e)", "(f)"), interleave=False
)


def test_a_robot_step_in_a_second_block_does_not_pull_the_human_out() -> None:
    """The human starts block A (a), the robot does the first step of block B (d): the
    human finishes A (b, c in either order) before B's rest. Before the fix pi was
    C_g(D + s) / sum_s C_g(D + s) = 2/8, 2/8, 4/8, with (e) -- leaving block A -- the
    most likely step."""
    g = bank_of(NESTED_NI)
    ix = g.vocab.index
    d = g.vocab.mask(["(a)", "(d)"])
    h = g.vocab.mask(["(a)"])
    assert g.next_counts(d, h) == (2, {ix["(b)"]: 1, ix["(c)"]: 1})
    assert g.pi_exact(ix["(e)"], d, h) == 0
    assert g.pi_exact(ix["(b)"], d, h) == Fraction(1, 2)
    # robot steps start no block: the robot did both, and the human may pick either block
    assert g.next_counts(d, 0) == (4, {ix["(b)"]: 1, ix["(c)"]: 1, ix["(e)"]: 2})
    # the human did both: two started blocks, the goal explains no further step
    assert g.next_counts(d, d) == (0, {})
    # a caller that does not say who did what: a human-only reading where it has a
    # completion, else the robot's (never stuck)
    assert g.next_counts(d) == g.next_counts(d, 0)
    a = g.vocab.mask(["(a)"])
    assert g.next_counts(a) == g.next_counts(a, a) == (2, {ix["(b)"]: 1, ix["(c)"]: 1})
    for done, human in [({"(a)", "(d)"}, {"(a)"}), ({"(a)", "(d)"}, set())]:
        check_against_brute(g, NESTED_NI, done, human)


def test_issue_example_counts() -> None:
    """The issue's shape: a human step, then a robot step that starts a second block of
    a non-interleaving clique; pi is (completions starting with s) / C_g(D), and C_g(D)
    equals the sum, with no renormalisation."""
    net = chain("(h)", clique(chain("(a)", "(b)"), chain("(c)", "(d)"), "(e)", interleave=False))
    g = bank_of(net)
    ix = g.vocab.index
    d = g.vocab.mask(["(h)", "(c)"])
    total, firsts = g.next_counts(d, g.vocab.mask(["(h)"]))
    # blocks [a b], [d], [e] in any order: 3! = 6, two of them start with each block
    assert (total, firsts) == (6, {ix["(a)"]: 2, ix["(d)"]: 2, ix["(e)"]: 2})
    assert sum(firsts.values()) == total
    check_against_brute(g, net, {"(h)", "(c)"}, {"(h)"})


def test_robot_step_in_one_alternative_commits_to_it() -> None:
    net = chain(
        "(t)",
        choice(chain("(s1)", "(s2)"), chain("(k1)", "(k2)")),
        "(f)",
    )
    g = bank_of(net)
    ix = g.vocab.index
    d = g.vocab.mask(["(t)", "(k1)"])
    h = g.vocab.mask(["(t)"])
    assert g.next_counts(d, h) == (1, {ix["(k2)"]: 1})
    # one step of each alternative: both are kept, their rest in either
    d2 = g.vocab.mask(["(t)", "(k1)", "(s1)"])
    assert g.next_counts(d2, h) == (2, {ix["(k2)"]: 1, ix["(s2)"]: 1})
    check_against_brute(g, net, {"(t)", "(k1)", "(s1)"}, {"(t)", "(s1)"})


def test_two_resolutions_with_the_same_sequence_count_once() -> None:
    """The robot did both alternatives of a choice: either resolution leaves (c)."""
    net = clique(choice("(a)", "(b)"), "(c)")
    g = bank_of(net)
    d = g.vocab.mask(["(a)", "(b)"])
    assert g.count(d, 0) == 1
    assert g.pi_exact(g.vocab.index["(c)"], d, 0) == 1
    # the same words from a resolution whose block the human started and one whose
    # block nobody started: the union, not the sum
    net2 = clique(chain(choice("(a)", "(b)"), "(d)"), "(e)", interleave=False)
    g2 = bank_of(net2)
    v = g2.vocab
    d2, h2 = v.mask(["(a)", "(b)"]), v.mask(["(a)"])
    assert g2.next_counts(d2, h2) == (2, {v.index["(d)"]: 1, v.index["(e)"]: 1})
    check_against_brute(g2, net2, {"(a)", "(b)"}, {"(a)"})


def test_the_table_after_a_robot_leg_frame(furniture) -> None:
    """Table: the human fetched the tabletop, the robot a leg frame (a block nobody
    started): both frames remain free to go first."""
    g = furniture.bank["Table"]
    v = g.vocab
    d = v.mask(["(fetch tabletop)", "(fetch back_legs)"])
    h = v.mask(["(fetch tabletop)"])
    total, firsts = g.next_counts(d, h)
    assert total == 4
    assert {v.steps[b]: k for b, k in firsts.items()} == {
        "(fetch front_legs)": 2,
        "(attach back_legs tabletop)": 2,
    }
    check_against_brute(
        g, g.goal.htn, {"(fetch tabletop)", "(fetch back_legs)"}, {"(fetch tabletop)"}
    )


# -- the belief over goals with choices and blocks, on joint histories ---------------------
def brute_posterior(nets, turns):
    """b(g) ∝ prod over the human's turns of (completions of D starting with s) / C_g(D)."""
    post = [Fraction(1, len(nets))] * len(nets)
    done: set[str] = set()
    human: set[str] = set()
    for agent, step in turns:
        if agent == "human":
            lik = []
            for net in nets:
                is_done, words = joint_completions(net, done, human)
                n = sum(1 for w in words if w and w[0] == step)
                lik.append(Fraction(n, len(words)) if n and not is_done else Fraction(0))
            new = [p * q for p, q in zip(post, lik, strict=True)]
            z = sum(new)
            post = [x / z for x in new] if z else post
            human.add(step)
        done.add(step)
    return post


@settings(max_examples=80, deadline=None)
@given(st.lists(networks(max_steps=5), min_size=2, max_size=3), st.integers(0, 2**31 - 1))
def test_belief_matches_brute_force_with_choices_and_blocks(nets, seed) -> None:
    goals = GoalSet(tuple(Goal(f"g{i}", n) for i, n in enumerate(nets)))
    bank = build_bank(goals)
    rng = np.random.default_rng(seed)
    true = bank.goals[int(rng.integers(len(nets)))]
    steps = sorted(bank.vocab.steps)
    belief, exact = uniform(bank), [Fraction(1, len(bank))] * len(bank)
    done = human = 0
    turns = []
    for _ in range(2 * len(steps)):
        left = [s for s in steps if not (done >> bank.vocab.index[s]) & 1]
        if not left:
            break
        if rng.random() < 0.4:  # the robot: any step not done yet, in g or not
            agent, step = "robot", left[int(rng.integers(len(left)))]
        else:  # the human follows the true goal's pi at this joint done-set
            dist = true.distribution(done, human)
            if not dist:
                break
            bits = sorted(dist)
            pick = bits[int(rng.choice(len(bits), p=[dist[b] for b in bits]))]
            agent, step = "human", bank.vocab.steps[pick]
        bit = bank.vocab.index[step]
        if agent == "human":
            belief = update(bank, belief, bit, done, human=human).belief
            exact, _ = update_exact(bank, exact, bit, done, human=human)
            human |= 1 << bit
        done |= 1 << bit
        turns.append((agent, step))
    ref = brute_posterior(nets, turns)
    assert exact == ref
    assert np.max(np.abs(belief - np.array([float(x) for x in ref]))) < 1e-12
    assert abs(belief.sum() - 1.0) < 1e-12


# -- a complete goal explains no further human step ----------------------------------------
COMPLETE_CASES = [
    # (x) then (y): complete; the robot did (z) of the other alternative
    (chain("(x)", choice("(y)", chain("(z)", "(w)"))), ["(x)", "(y)"], ["(z)"], "(w)"),
    # (x) (y) complete the first alternative; before the fix the robot's (z) of the
    # second kept pi((w)) = 1 for the complete goal, so it kept its belief
    (choice(chain("(x)", "(y)"), chain("(z)", "(w)")), ["(x)", "(y)"], ["(z)"], "(w)"),
]


@pytest.mark.parametrize("epsilon", [0.0, 0.2])
@pytest.mark.parametrize(("small", "by_human", "by_robot", "nxt"), COMPLETE_CASES)
def test_a_complete_goal_drops_at_the_next_human_step(
    small, by_human, by_robot, nxt, epsilon
) -> None:
    """A goal completed through one alternative (the robot did a step of the other) has
    pi = 0 for every step, with or without noise, and loses its belief at once."""
    big = chain("(x)", "(y)", "(z)", "(w)", "(v)")
    bank = build_bank(GoalSet((Goal("small", small), Goal("big", big))))
    ix = bank.vocab.index
    human = bank.vocab.mask(by_human)
    done = human | bank.vocab.mask(by_robot)
    g = bank["small"]
    assert g.is_complete(done)
    assert g.next_counts(done, human) == (1, {})
    assert all(g.pi(b, done, human) == 0 for b in bank.vocab.index.values())
    assert not g.distribution(done, human)
    res = update(bank, np.array([0.5, 0.5]), ix[nxt], done, epsilon, 3, human=human)
    assert not res.inconsistent
    assert res.belief[bank.index("small")] == 0.0
    assert res.belief[bank.index("big")] == 1.0
    check_against_brute(g, small, set(by_human) | set(by_robot), set(by_human))


def test_every_goal_complete_keeps_a_defined_belief() -> None:
    bank = build_bank(GoalSet((Goal("a", chain("(x)")), Goal("b", chain("(x)", "(y)")))), ["(z)"])
    ix = bank.vocab.index
    done = (1 << ix["(x)"]) | (1 << ix["(y)"])
    for eps in (0.0, 0.3):
        res = update(bank, np.array([0.25, 0.75]), ix["(z)"], done, eps, 2, human=done)
        assert res.inconsistent
        assert np.array_equal(res.belief, [0.25, 0.75])


def test_the_tracker_tells_the_filter_who_did_what(furniture) -> None:
    """Furniture: the robot fetched the front legs (a block nobody started), then the
    human fetched the back legs. Table keeps its belief (the done-set alone would say
    the front block was started and must be finished first), and the tracker's belief
    equals the brute-force posterior over the three goals' completions."""
    from cdp_symbolic.inference.tracker import Tracker

    bank = furniture.bank
    turns = [
        ("human", "(fetch tabletop)"),
        ("robot", "(fetch front_legs)"),
        ("human", "(fetch back_legs)"),
        ("robot", "(attach front_legs tabletop)"),
        ("human", "(attach back_legs tabletop)"),
    ]
    tr = Tracker(furniture.task, bank)
    for agent, step in turns:
        tr.apply(agent, step)
    assert tr.human_done == bank.vocab.mask([s for a, s in turns if a == "human"])
    assert tr.inconsistent == 0
    ref = brute_posterior([g.goal.htn for g in bank.goals], turns)
    assert np.max(np.abs(tr.belief - np.array([float(x) for x in ref]))) < 1e-12
    assert tr.belief[bank.index("Table")] == 1.0
    # copies carry who did what
    assert tr.copy().human_done == tr.human_done
