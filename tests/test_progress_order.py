"""Issue 22 item 3: a step of a ruled-out choice alternative is never progress, and the
planner orders robot candidates by one rule whatever their number."""

from __future__ import annotations

import numpy as np
from brute import language
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import networks

from cdp_symbolic.htn.model import Goal, GoalSet, chain, choice
from cdp_symbolic.planning.costs import DelegationCost, IgmCost, path_progress, progresses
from cdp_symbolic.planning.rhp import Root
from cdp_symbolic.planning.tree import Expander, Move, Node, TreeConfig, Width
from cdp_symbolic.policies import build_bank


@settings(max_examples=60, deadline=None)
@given(networks(max_steps=6), st.data())
def test_progress_is_part_of_some_completion_brute_force(net, data) -> None:
    """progresses(g, D, s) iff some linearization of g starts with a prefix whose set
    is D and holds s after it."""
    bank = build_bank(GoalSet((Goal("g", net),)))
    g = bank.goals[0]
    lang = sorted(language(net))
    word = data.draw(st.sampled_from(lang))
    k = data.draw(st.integers(0, len(word)))
    prefix = set(word[:k])
    done = bank.vocab.mask(prefix)
    for s in bank.vocab.steps:
        want = any(set(w[:k]) == prefix and s in w[k:] for w in lang)
        assert progresses(g, done, bank.vocab.index[s]) == want, (s, prefix)


def _bank():
    # a goal whose tool is a choice: the human's first tool step rules out the other
    net = chain("(get)", choice(chain("(fetch a)", "(use a)"), chain("(fetch b)", "(use b)")))
    return build_bank(GoalSet((Goal("g", net), Goal("h", chain("(get)", "(other)")))))


def test_a_ruled_out_choice_step_is_not_progress() -> None:
    bank = _bank()
    g, ix = bank.goals[0], bank.vocab.index
    done = bank.vocab.mask(["(get)", "(fetch a)"])
    assert progresses(g, done, ix["(use a)"])
    assert not progresses(g, done, ix["(fetch b)"])  # in g's step set, but ruled out
    assert not progresses(g, done, ix["(use b)"])
    assert not progresses(g, done, ix["(fetch a)"])  # done already
    assert not progresses(g, done, ix["(other)"])  # not g's
    assert progresses(g, bank.vocab.mask(["(get)"]), ix["(fetch b)"])  # still open


def _leaf(bank, done_before, path):
    done = done_before
    for m in path:
        done |= 1 << m.bit
    n = len(bank)
    return Node(0, done, np.full(n, 1.0 / n), np.ones(n), tuple(path))


def test_igm_and_delegation_score_the_ruled_out_tool_as_off() -> None:
    bank = _bank()
    ix = bank.vocab.index
    done = bank.vocab.mask(["(get)", "(fetch a)"])
    other = Move("robot", "(fetch b)", 0, ix["(fetch b)"])
    right = Move("robot", "(use a)", 0, ix["(use a)"])
    belief = np.array([1.0, 0.0])
    root = Root(0, done, belief, ())
    bad, good = _leaf(bank, done, [other]), _leaf(bank, done, [right])
    assert path_progress(bank.goals[0], bad, "robot") == (0, 1)
    assert path_progress(bank.goals[0], good, "robot") == (1, 0)
    igm = IgmCost(bank)
    assert igm(root, bad)[1]["fit"] == 0 and igm(root, bad)[1]["off"] == 1
    assert igm(root, good)[1]["fit"] == 1 and igm(root, good)[0] < igm(root, bad)[0]
    bd = DelegationCost(bank)
    assert bd(root, bad)[1]["Q"] == 0.0 and bd(root, good)[1]["Q"] == 1.0
    # along a path: the human fetches b, after which the robot's (use a) is off
    human_b = Move("human", "(fetch b)", 0, ix["(fetch b)"])
    robot_a = Move("robot", "(use a)", 0, ix["(use a)"])
    start = bank.vocab.mask(["(get)"])
    leaf = _leaf(bank, start, [human_b, robot_a])
    assert path_progress(bank.goals[0], leaf) == (1, 1)


def test_robot_candidates_are_ordered_by_probability_for_any_width(furniture) -> None:
    """With few candidates (<= robot_top) the list is ordered as with many: probability
    under the belief, then goals sharing the step, then name."""
    bank, task = furniture.bank, furniture.task
    n = len(bank)
    for belief in (np.full(n, 1 / n), np.arange(1, n + 1) / (n * (n + 1) / 2)):
        for width in (Width.BELIEF, Width.FULL):
            ex = Expander(task, bank, TreeConfig(depth=2, robot_top=50, width=width))
            node = Node(task.init, 0, belief, np.ones(n))
            moves = ex.moves(node.state, node.done, ex.robot)
            assert len(moves) > 2
            got = ex.robot_moves(node)
            assert sorted(m.step for m in got) == [m.step for m in moves]  # name-sorted
            p = ex.mixture(moves, node.done, node.belief)
            key = {m.step: (-p[i], -ex.share(m.bit), m.step) for i, m in enumerate(moves)}
            assert [m.step for m in got] == sorted(key, key=key.get)
            cut = Expander(task, bank, TreeConfig(depth=2, robot_top=2)).robot_moves(node)
            assert [m.step for m in cut] == [m.step for m in got][:2]
