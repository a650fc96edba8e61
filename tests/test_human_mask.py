"""Callers that replay a joint history pass who did each step (SPEC §2): the simulated
human, the planner's tree and the filter then read pi at done-sets that robot steps reach
exactly as the brute-force enumeration of completions (tests/brute.py) does.

(1) the simulator against a random robot on furniture (a non-interleaving clique and
choices): no filter update is inconsistent (every goal at likelihood 0 would mean the
simulated human took a step that its own goal's pi gives 0);
(2) every leaf of the receding-horizon tree (likelihood of F, belief, the human's mask)
against an enumeration of the joint futures in exact arithmetic, on a small spec with a
non-interleaving clique and a choice, at a root where the robot did a step first.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from brute import joint_completions
from test_expectimax import tiny_domain

from cdp_symbolic.htn.model import chain, choice, clique
from cdp_symbolic.inference.tracker import Tracker
from cdp_symbolic.planning import Expander, Root, TreeConfig, search
from cdp_symbolic.planning.tree import Width
from cdp_symbolic.scenarios.collab import Context, Decision, run_episode


class RandomRobot:
    """Any applicable robot step or a pass, uniformly: it reaches done-sets that robot
    steps reach (out of order, inside blocks, in one alternative of a choice)."""

    def decide(self, ctx: Context, rng: np.random.Generator) -> Decision:
        tr, ex = ctx.tracker, ctx.expander
        moves = ex.moves(tr.state, tr.done, ex.robot)
        k = int(rng.integers(len(moves) + 1))
        return Decision(moves[k] if k < len(moves) else None, {})


def test_random_robot_episodes_make_no_inconsistent_update(furniture) -> None:
    """200 episodes (before the simulator passed ``human_done``: 2 of them had an
    inconsistent update; 600 episodes: 10)."""
    bank = furniture.bank
    assert any(g.root.has_block for g in bank.goals)  # the case this is about
    bad, robot_steps = 0, 0
    for e in range(200):
        gi = e % len(bank)
        ctx = Context(
            Tracker(furniture.task, bank), Expander(furniture.task, bank, TreeConfig()), gi
        )
        ep = run_episode(ctx, RandomRobot(), gi, np.random.default_rng(e))
        assert bank.goals[gi].is_complete(ctx.tracker.done)
        bad += ctx.tracker.inconsistent
        robot_steps += sum(1 for t in ep.turns if t.agent == "robot" and t.step is not None)
    assert robot_steps > 200  # the robot did act, often
    assert bad == 0


# -- (2) the tree against an enumeration ------------------------------------------------
NETS = [
    # a non-interleaving clique: the human finishes the block it started
    clique(chain("(a)", "(b)"), chain("(c)", "(d)"), interleave=False),
    # a choice: a robot step in one alternative commits to it
    choice(chain("(a)", "(c)"), chain("(b)", "(d)")),
    chain("(c)", clique("(a)", "(d)")),
]


def _names(bank, mask: int) -> set[str]:
    return set(bank.vocab.names(mask))


def _pi(net, bank, bit: int, done: int, human: int) -> Fraction:
    """pi_g(s | D) by enumeration: completions of D that start with s / all of them."""
    is_done, words = joint_completions(net, _names(bank, done), _names(bank, human))
    if is_done or not words:
        return Fraction(0)
    s = bank.vocab.steps[bit]
    return Fraction(sum(1 for w in words if w and w[0] == s), len(words))


def _complete(net, bank, done: int) -> bool:
    return joint_completions(net, _names(bank, done), set())[0]


def _brute_leaves(task, bank, nets, state, done, human, belief, depth):
    """{path: (lik, belief, human)} of every full-width joint future, as the tree expands
    it: the robot takes any applicable step (or passes when it has none), the human any
    applicable step of positive mixture mass; a finished goal gives a real step 0."""
    out: dict[tuple[str, ...], tuple[list[Fraction], list[Fraction], int]] = {}

    def moves(st, d, agent):
        got = []
        for a in task.applicable(st):
            act = task.actions[a]
            bit = bank.vocab.index[act.step]
            if act.agent == agent and not (d >> bit) & 1:
                got.append((a, bit))
        return got

    def go(st, d, h, b, lik, path, ply):
        if ply >= depth:
            if path:
                out[path] = (lik, b, h)
            return
        agent = "robot" if ply % 2 == 0 else "human"
        kids = []
        for a, bit in moves(st, d, agent):
            pis = [Fraction(0) if _complete(n, bank, d) else _pi(n, bank, bit, d, h) for n in nets]
            if agent == "human":
                mix = sum(p * q for p, q in zip(b, pis, strict=True))
                if mix == 0:
                    continue
                post = [p * q for p, q in zip(b, pis, strict=True)]
                nb = [p / sum(post) for p in post]
                nh = h | (1 << bit)
            else:
                nb, nh = b, h
            kids.append((task.successor(st, a), d | (1 << bit), nh, nb, bit, pis))
        if not kids:
            if agent == "robot":
                go(st, d, h, b, lik, path, ply + 1)
            elif path:
                out[path] = (lik, b, h)
            return
        for st2, d2, h2, b2, bit, pis in kids:
            lik2 = [x * p for x, p in zip(lik, pis, strict=True)]
            go(st2, d2, h2, b2, lik2, path + (bank.vocab.steps[bit],), ply + 1)

    go(state, done, human, belief, [Fraction(1)] * len(nets), (), 0)
    return out


def _tree_leaves(task, bank, root, depth):
    seen: dict[tuple[str, ...], tuple[np.ndarray, np.ndarray, int | None]] = {}

    def record(r, leaf):
        if not leaf.tail:  # done-leaves are checked by their own rule (below)
            seen[tuple(m.step for m in leaf.path)] = (leaf.lik, leaf.belief, leaf.human)
        return 0.0, {}

    cfg = TreeConfig(depth=depth, robot_top=None, human_top=64, width=Width.FULL)
    search(Expander(task, bank, cfg), root, record)
    return seen


@pytest.mark.parametrize("depth", [2, 3, 4])
def test_tree_leaves_equal_the_enumeration_after_a_robot_step(depth) -> None:
    task, bank = tiny_domain(NETS)
    tr = Tracker(task, bank)
    tr.apply("robot", "(c)")  # inside the clique's second block, g1's second alternative
    tr.apply("human", "(a)")  # the human starts the clique's first block
    assert tr.inconsistent == 0
    exact = [Fraction(1, 4), Fraction(1, 2), Fraction(1, 4)]  # pi(a) = 1/2, 1, 1/2
    assert np.allclose([float(p) for p in exact], tr.belief, rtol=0, atol=1e-15)
    want = _brute_leaves(task, bank, NETS, tr.state, tr.done, tr.human_done, exact, depth)
    root = Root(tr.state, tr.done, tr.belief, (), tr.human_done)
    got = _tree_leaves(task, bank, root, depth)
    assert set(got) == set(want) and want
    for path, (lik, b, h) in want.items():
        g_lik, g_b, g_h = got[path]
        assert g_h == h, path
        assert np.allclose(g_lik, [float(x) for x in lik], rtol=0, atol=1e-12), path
        assert np.allclose(g_b, [float(x) for x in b], rtol=0, atol=1e-12), path
    # without the mask the tree reads D as a human-only history: a different tree
    blind = _tree_leaves(task, bank, Root(tr.state, tr.done, tr.belief, ()), depth)
    assert set(blind) != set(want) or any(
        not np.allclose(blind[p][0], [float(x) for x in want[p][0]], atol=1e-12) for p in want
    )


def test_dist_matrix_and_switch_targets_read_who_did_what() -> None:
    """M(s, H)'s rows and the switching human's targets at (D, H) equal the enumeration:
    after robot (c), human (a), the clique's goal must go on with (b), not (d)."""
    from cdp_symbolic.inference.cdp import dist_matrix
    from cdp_symbolic.scenarios.collab import switch_targets

    task, bank = tiny_domain(NETS)
    tr = Tracker(task, bank)
    tr.apply("robot", "(c)")
    tr.apply("human", "(a)")
    mat, support = dist_matrix(bank, tr.done, [0, 1, 2], tr.human_done)
    for row, net in zip(mat, NETS, strict=True):
        want = {}
        if not _complete(net, bank, tr.done):
            for bit in range(len(bank.vocab)):
                p = _pi(net, bank, bit, tr.done, tr.human_done)
                if p:
                    want[bit] = float(p)
        else:
            want[-1] = 1.0
        got = {s: float(v) for s, v in zip(support, row, strict=True) if v}
        assert got == pytest.approx(want, abs=1e-12)
    assert mat[0][support.index(bank.vocab.index["(b)"])] == 1.0
    # the human left the clique's block it started (a, then c): g0 explains nothing more
    tr = Tracker(task, bank)
    tr.apply("human", "(a)")
    tr.apply("human", "(c)")
    assert _names(bank, tr.human_done) == {"(a)", "(c)"}
    assert bank.goals[0].count(tr.done, tr.human_done) == 0
    assert not joint_completions(NETS[0], {"(a)", "(c)"}, {"(a)", "(c)"})[1]
    assert 0 not in switch_targets(bank, 1, tr.done, tr.human_done)
    assert 0 in switch_targets(bank, 1, tr.done)  # the blind reading falls back
