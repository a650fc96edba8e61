"""The expectimax planner (issue 16): against a brute-force enumeration in Fractions,
at the end of the task, and through the registry."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import networks
from test_end_of_task import PLAIN

from cdp_symbolic.baselines.registry import METHODS
from cdp_symbolic.evaluation.options import EvalOptions
from cdp_symbolic.evaluation.runner import plan_jobs, run_jobs
from cdp_symbolic.grounding.task import GroundAction, GroundTask
from cdp_symbolic.htn.model import Goal, GoalSet, Node, NodeKind
from cdp_symbolic.inference.belief import uniform, update
from cdp_symbolic.inference.tracker import Tracker
from cdp_symbolic.planning.costs import progresses
from cdp_symbolic.planning.expectimax import ExpectConfig, Expectimax, LeafTerm
from cdp_symbolic.planning.tree import Expander, TreeConfig
from cdp_symbolic.policies.bank import build_bank
from cdp_symbolic.scenarios.collab import Context, run_episode

AGENTS = ("human", "robot")


def _step(name: str) -> Node:
    return Node(NodeKind.STEP, step=f"({name})")


def _chain(*names: str) -> Node:
    return Node(NodeKind.CHAIN, children=tuple(_step(n) for n in names))


def _clique(*names: str) -> Node:
    return Node(NodeKind.CLIQUE, children=tuple(_step(n) for n in names))


def tiny_task(steps: list[str], needs: dict[str, str] | None = None) -> GroundTask:
    """Every step doable by either agent; atom (did s) marks it; ``needs[s] = t``: s
    needs (did t) in the PDDL state, so the state, not only D, decides what applies."""
    needs = needs or {}
    atoms = tuple(f"(did {s[1:-1]})" for s in steps)
    bit = {s: i for i, s in enumerate(steps)}
    acts = tuple(
        GroundAction(
            f"({s[1:-1]} {a})",
            s[1:-1],
            (a,),
            a,
            s,
            (1 << bit[needs[s]]) if s in needs else 0,
            0,
            1 << bit[s],
            0,
        )
        for s in steps
        for a in AGENTS
    )
    return GroundTask.build("tiny", atoms, acts, 0, 0, 0, (), AGENTS, 0)


def tiny_domain(nets: list[Node], needs: dict[str, str] | None = None):
    goals = GoalSet(tuple(Goal(f"g{i}", n) for i, n in enumerate(nets)))
    bank = build_bank(goals)
    return tiny_task(list(bank.vocab.steps), needs), bank


# -- the reference: every joint future, in exact arithmetic -----------------------------
def _row(g, done: int):
    """pi_g(. | D) exactly; a finished goal's only move is "done"."""
    en = g.enabled(done)
    return {b: g.pi_exact(b, done) for b in en} if en else {-1: Fraction(1)}


def _m(bank, done: int, b: list[Fraction]) -> Fraction:
    """M(s, H): sum over live pairs of the total variation of their next steps."""
    rows = [_row(g, done) for g, p in zip(bank.goals, b, strict=True) if p > 0]
    out = Fraction(0)
    for i in range(len(rows)):
        for j in range(i + 1, len(rows)):
            keys = rows[i].keys() | rows[j].keys()
            out += sum(abs(rows[i].get(k, 0) - rows[j].get(k, 0)) for k in keys) / 2
    return out


def _entropy(b: list[Fraction]) -> float:
    return -sum(float(p) * math.log2(p) for p in b if p > 0)


def _norm(b: list[Fraction]) -> list[Fraction]:
    z = sum(b)
    return [p / z for p in b]


class Brute:
    """The objective by enumeration: robot choices minimised, human replies weighted by
    their exact probability, a finished goal ending the episode with its belief mass."""

    def __init__(self, task, bank, depth, lam, term, eps=Fraction(0)):
        self.task, self.bank, self.depth = task, bank, depth
        self.lam, self.term, self.eps = Fraction(lam), term, eps

    def moves(self, state, done, agent):
        out = []
        for a in self.task.applicable(state):
            act = self.task.actions[a]
            bit = self.bank.vocab.index[act.step]
            if act.agent == agent and not (done >> bit) & 1:
                out.append((a, bit))
        return out

    def info(self, done, b):
        return _entropy(b) if self.term is LeafTerm.ENTROPY else -_m(self.bank, done, b)

    def total(self, v):
        return v[0] + self.lam * v[1]

    def value(self, state, done, b, ply):
        fin = [not (g.mask & ~done) for g in self.bank.goals]
        p_end = sum(p for p, f in zip(b, fin, strict=True) if f)
        if p_end == 0:
            return self.running(state, done, b, ply)
        if self.term is LeafTerm.ENTROPY:
            end = _entropy(_norm([p if f else 0 for p, f in zip(b, fin, strict=True)]))
        else:
            end = -_m(self.bank, done, b)
        if p_end == 1:
            return Fraction(0), end
        w, i = self.running(
            state, done, _norm([0 if f else p for p, f in zip(b, fin, strict=True)]), ply
        )
        return (1 - p_end) * w, p_end * end + (1 - p_end) * i

    def robot(self, state, done, b, ply, a, bit):
        # progress as costs.progresses (brute-forced in test_progress_order.py): a step
        # of a choice alternative the done steps ruled out is extra
        waste = 1 - sum(
            p for p, g in zip(b, self.bank.goals, strict=True) if progresses(g, done, bit)
        )
        w, i = self.value(self.task.successor(state, a), done | (1 << bit), b, ply + 1)
        return waste + w, i

    def running(self, state, done, b, ply):
        if ply >= self.depth:
            return Fraction(0), self.info(done, b)
        if ply % 2 == 0:
            kids = [
                self.robot(state, done, b, ply, a, bit)
                for a, bit in self.moves(state, done, "robot")
            ]
            if not kids:
                return self.value(state, done, b, ply + 1)
            return min(kids, key=self.total)
        replies = self.moves(state, done, "human")
        if not replies:
            return Fraction(0), self.info(done, b)
        n = len(replies)
        pis = [[g.pi_exact(bit, done) for g in self.bank.goals] for _, bit in replies]
        mix = [sum(p * q for p, q in zip(b, pi, strict=True)) for pi in pis]
        z = sum(mix)
        w_tot, i_tot = Fraction(0), Fraction(0)
        for (a, bit), pi, m in zip(replies, pis, mix, strict=True):
            p = (1 - self.eps) * m / z + self.eps / n
            if p == 0:
                continue
            lik = [(1 - self.eps) * q + self.eps / n for q in pi]
            post = [q * x for q, x in zip(lik, b, strict=True)]
            post = _norm(post) if sum(post) > 0 else b
            w, i = self.value(self.task.successor(state, a), done | (1 << bit), post, ply + 1)
            w_tot += p * w
            i_tot += p * i
        return w_tot, i_tot

    def first_moves(self, state, done, b):
        fin = [not (g.mask & ~done) for g in self.bank.goals]
        keep = [0 if f else p for p, f in zip(b, fin, strict=True)]
        b = _norm(keep) if sum(keep) > 0 else b
        return {
            self.bank.vocab.steps[bit]: self.robot(state, done, b, 0, a, bit)
            for a, bit in self.moves(state, done, "robot")
        }


def _root(task, bank, turns):
    """(state, done, exact belief, float belief) after a joint history."""
    state, done = task.init, 0
    b = [Fraction(1, len(bank))] * len(bank)
    fb = uniform(bank)
    for agent, step in turns:
        bit = bank.vocab.index[step]
        if agent == "human":
            post = [g.pi_exact(bit, done) * p for g, p in zip(bank.goals, b, strict=True)]
            b = _norm(post)
            fb = update(bank, fb, bit, done).belief
        state = task.successor(state, task.step_action(agent, step))
        done |= 1 << bit
    return state, done, b, fb


def _check(task, bank, turns, depth, lam, term, eps=Fraction(0)):
    state, done, b, fb = _root(task, bank, turns)
    ex = Expander(task, bank, TreeConfig(depth=depth, robot_top=None))
    got = Expectimax(ex, ExpectConfig(float(lam), term, coverage=1.0), float(eps))
    got = {m.step: v for m, v in got.first_moves(state, done, fb)}
    want = Brute(task, bank, depth, lam, term, eps).first_moves(state, done, b)
    assert set(got) == set(want) and want
    for step, (w, i) in want.items():
        v = got[step]
        assert v.pruned == 0.0
        assert v.waste == pytest.approx(float(w), abs=1e-12), step
        if lam:  # lam = 0 never reads the leaf term (the planner skips it)
            assert v.info == pytest.approx(float(i), abs=1e-9), step
        assert v.total(float(lam)) == pytest.approx(
            float(w + Fraction(lam) * Fraction(i)), abs=1e-9
        )
    return want


HAND = [
    _chain("a", "b", "c"),
    _clique("a", "b", "d"),
    Node(NodeKind.CHAIN, children=(_step("b"), _clique("a", "c"))),
    _clique("c", "d"),
]
NEEDS = {"(d)": "(a)"}  # (d) needs (did a): the PDDL state prunes some moves


@pytest.mark.parametrize("term", list(LeafTerm))
@pytest.mark.parametrize("lam", [0, 1, 10])
@pytest.mark.parametrize("eps", [Fraction(0), Fraction(1, 10)])
@pytest.mark.parametrize("turns", [(), (("human", "(a)"),), (("human", "(b)"), ("robot", "(a)"))])
def test_first_move_values_equal_the_enumeration(term, lam, eps, turns) -> None:
    task, bank = tiny_domain(HAND, NEEDS)
    want = _check(task, bank, list(turns), 4, lam, term, eps)
    if term is LeafTerm.CDP:  # M is rational: the reference is exact end to end
        assert all(isinstance(i, Fraction) for _, i in want.values())


@settings(max_examples=12, deadline=None)
@given(
    st.lists(networks(max_steps=4, choice=False), min_size=2, max_size=3),
    st.sampled_from(list(LeafTerm)),
    st.sampled_from([0, 1, 5]),
)
def test_random_banks_equal_the_enumeration(nets, term, lam) -> None:
    task, bank = tiny_domain(nets)
    _check(task, bank, [], 4, lam, term)


def test_the_table_key_needs_the_belief() -> None:
    """Same done-set and PDDL state, same human and robot sets, different interleavings:
    different posteriors, so (D, state, depth) alone would not be an exact key."""
    task, bank = tiny_domain([_chain("a", "b"), _clique("a", "b"), _step("x")])
    one = _root(task, bank, [("human", "(a)"), ("robot", "(x)"), ("human", "(b)")])
    two = _root(task, bank, [("human", "(b)"), ("robot", "(x)"), ("human", "(a)")])
    assert one[:2] == two[:2]
    assert one[2] != two[2]  # chain(a, b) is ruled out by b before a


def test_coverage_prunes_by_reported_mass(kitchen) -> None:
    tr = Tracker(kitchen.task, kitchen.bank)
    tr.apply("human", "(gather oats)")
    ex = Expander(kitchen.task, kitchen.bank, TreeConfig(depth=2, robot_top=3))
    full = Expectimax(ex, ExpectConfig(coverage=1.0))
    cut = Expectimax(Expander(kitchen.task, kitchen.bank, ex.config), ExpectConfig(coverage=0.5))
    replies, probs, left = cut.replies(tr.state, tr.done, tr.belief)
    assert 0 < left <= 0.5 + 1e-12 and probs.sum() + left == pytest.approx(1.0)
    assert list(probs) == sorted(probs, reverse=True)
    for (m, v), (m2, v2) in zip(
        full.first_moves(tr.state, tr.done, tr.belief),
        cut.first_moves(tr.state, tr.done, tr.belief),
        strict=True,
    ):
        assert m == m2 and v.pruned == pytest.approx(0.0, abs=1e-12)
        assert 0 < v2.pruned <= 0.5 + 1e-12


@pytest.fixture(scope="module")
def serve_left(kitchen):
    tr = Tracker(kitchen.task, kitchen.bank)
    for i, s in enumerate(PLAIN):
        tr.apply("human" if i % 2 == 0 else "robot", s)
    return tr


@pytest.mark.parametrize("name", ["expect-entropy", "expect-cdp"])
@pytest.mark.parametrize("lam", [None, 0.0, 10.0])
def test_it_serves_plain_oatmeal(kitchen, serve_left, name, lam) -> None:
    """Only (serve pan) left, b(Plain Oatmeal) = 0.75: the robot serves, by cost."""
    m = METHODS[name]
    assert serve_left.belief[kitchen.bank.index("Plain Oatmeal")] == pytest.approx(0.75, abs=0.01)
    opts = EvalOptions(lambda2=lam).cost_options()
    ctx = Context(serve_left.copy(), Expander(kitchen.task, kitchen.bank, m.tree))
    dec = m.build(kitchen.bank, opts).decide(ctx, np.random.default_rng(0))
    assert dec.move is not None and dec.move.step == "(serve pan)"
    assert dec.considered[0][0] == "(serve pan)" and dec.considered[1][1] > dec.considered[0][1]
    assert dec.terms["ties"] == 1


@pytest.mark.parametrize("name", sorted(METHODS))
def test_every_registry_method_plays_an_episode(furniture, name) -> None:
    m = METHODS[name]
    ctx = Context(
        Tracker(furniture.task, furniture.bank), Expander(furniture.task, furniture.bank, m.tree), 0
    )
    run_episode(ctx, m.build(furniture.bank), 0, np.random.default_rng(0), name)
    assert furniture.bank.goals[0].is_complete(ctx.tracker.done)


@pytest.mark.parametrize("eps", [0.0, 0.1])
def test_runner_plays_the_new_methods_deterministically(furniture, eps) -> None:
    jobs = plan_jobs(["expect-entropy", "expect-cdp"], len(furniture.bank), 1)
    opts = EvalOptions(epsilon=eps)
    a = run_jobs(furniture.task, furniture.bank, jobs, 1, options=opts)
    b = run_jobs(furniture.task, furniture.bank, jobs, 1, options=opts)
    assert [e.to_json() for e in a] == [e.to_json() for e in b]
    # two chance plies, each cut at 1 % at most
    assert all(t.terms.get("pruned", 0.0) <= 1 - 0.99**2 + 1e-9 for e in a for t in e.turns)
