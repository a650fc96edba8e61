"""The fast executability check and distinctiveness pass against their previous forms.

``reference_check_executable`` and ``ReferenceTally`` are the implementations these
replaced, kept as the reference with their logic unchanged (``tools/bench_checks.py``
times both): the new ones must give identical results, failures, trails and random
draws included. The
fast forms of "what an agent can do now" (``moves.joint_masks``, ``moves.PackedMoves``)
and of ``enabled_g(D)`` (``GoalBank.enabled_after``, ``GoalBank.enabled_rows``) are
checked against the one definition each (``moves.is_open``, ``GoalBank.enabled``).
"""

from __future__ import annotations

from collections import deque
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import networks

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.grounding.task import GroundAction, GroundTask
from cdp_symbolic.htn.model import Goal, GoalSet, chain
from cdp_symbolic.inference import distinct
from cdp_symbolic.policies import build_bank
from cdp_symbolic.policies.bank import GoalBank
from cdp_symbolic.policies.checks import (
    CheckResult,
    _check_sampled,
    _condition_ok,
    check_executable,
    unmet_condition,
    unmet_preconditions,
)
from cdp_symbolic.policies.moves import is_open, joint_key, joint_masks, pack_moves
from cdp_symbolic.policies.sampling import sample_sequence

BAD = Path(__file__).parent / "data" / "bad" / "htn"


# -- the references: the implementations before the fast ones -------------------------


def reference_check_executable(
    task: GroundTask, goal: GoalBank, limit: int, samples: int, rng: np.random.Generator
) -> CheckResult:
    """``check_executable`` as it was: a BFS over (done-set, state) tuples."""
    names = goal.vocab.steps
    start = (0, task.init)
    parent: dict = {start: None}
    queue = deque([start])

    def trail(node, last):
        out = [last] if last else []
        while parent[node] is not None:
            node, turn = parent[node]
            out.append(turn)
        return tuple(reversed(out))

    doers = {
        b: [
            (ag, a)
            for ag in task.agents_for(names[b])
            if (a := task.step_action(ag, names[b])) is not None
        ]
        for b in goal.bits
    }
    while queue:
        node = queue.popleft()
        done, state = node
        if goal.is_complete(done):
            if not _condition_ok(task, goal, state):
                why = "goal condition not satisfied"
                unmet = unmet_condition(task, goal, state)
                return CheckResult(
                    goal.name, False, True, len(parent), trail(node, None), why, unmet
                )
            continue
        for b in goal.enabled(done):
            if not doers[b]:
                last = ("?", names[b])
                why = "no agent can perform the step"
                return CheckResult(goal.name, False, True, len(parent), trail(node, last), why)
            nd = done | (1 << b)
            for agent, a in doers[b]:
                if not is_open(task, goal.vocab, state, done, a):
                    last, why = (str(agent), names[b]), "step not applicable"
                    unmet = unmet_preconditions(task, task.actions[a], state)
                    return CheckResult(
                        goal.name, False, True, len(parent), trail(node, last), why, unmet
                    )
                nxt = (nd, task.successor(state, a))
                if nxt not in parent:
                    parent[nxt] = (node, (str(agent), names[b]))
                    queue.append(nxt)
        if len(parent) > limit:
            return _check_sampled(task, goal, samples, rng)
    return CheckResult(goal.name, True, True, len(parent))


def _reference_step_table(gb, done, alive):
    by_step: dict[int, int] = {}
    complete = 0
    for a in distinct.iter_bits(alive):
        g = gb[a]
        en = g.enabled(done)
        if not en and g.is_complete(done):
            complete |= 1 << a
        for s in en:
            by_step[s] = by_step.get(s, 0) | (1 << a)
    return dict(sorted(by_step.items())), complete


class ReferenceTally(distinct._Tally):
    """``_Tally`` with the ``expand`` it had: a step table per done-set of the level."""

    def expand(self, level, t, room):
        gb, counts, e_num, before, reveal = (
            self.gb,
            self.counts,
            self.e_num,
            self.before,
            self.reveal,
        )
        nxt, back, union = {}, {}, {}
        for done, alive in level:
            union[done] = union.get(done, 0) | alive
        tables: dict = {}
        for state, n in level.items():
            done, alive = state
            table = tables.get(done)
            if table is None:
                table = tables[done] = _reference_step_table(gb, done, union[done])
            by_step, complete = table
            for a in distinct.iter_bits(alive & complete):
                e_num[a] += t * n
            for s, owners in by_step.items():
                nl = alive & owners
                if not nl:
                    continue
                d2 = done | (1 << s)
                if nl & (nl - 1):
                    key = (d2, nl)
                    if key in nxt:
                        nxt[key] += n
                        continue
                    if len(nxt) >= room:
                        raise distinct._Overflow
                    nxt[key] = n
                    back[key] = (state, s)
                    continue
                a = nl.bit_length() - 1
                mass = n * counts[a](d2)
                e_num[a] += (t + 1) * mass
                reveal[a][s] = reveal[a].get(s, 0) + mass
                if not gb[a].is_complete(d2):
                    before[a] += mass
        return nxt, back


def reference_distinctiveness(bank, *args, **kwargs):
    """``distinctiveness`` with the reference expansion."""
    with mock.patch.object(distinct, "_Tally", ReferenceTally):
        return distinct.distinctiveness(bank, *args, **kwargs)


def fields(x) -> tuple:
    return tuple(getattr(x, f) for f in x.__slots__)


def distinct_fields(d) -> tuple:
    ident = tuple(fields(g) for g in d.identification)
    return (*fields(d)[:5], ident, d.wcd_max, d.most_ambiguous(3))


# -- random tasks -------------------------------------------------------------------------

AGENTS = ("human", "robot")


@st.composite
def tasks(draw, steps: tuple[str, ...], atoms: int = 6):
    """A task over ``steps`` for a human and a robot: random masks, sparse (preconditions
    the sparser the more tasks pass), doers alike or not, rarely a step nobody can do."""
    mask = st.integers(0, (1 << atoms) - 1)
    sparsity = draw(st.integers(2, 6))

    def sparse(k: int) -> int:
        out = draw(mask)
        for _ in range(k - 1):
            out &= draw(mask)
        return out

    actions = []
    for s in steps:
        first = None
        for agent in AGENTS:
            if draw(st.integers(0, 14)) == 0:
                continue
            masks = (sparse(sparsity), sparse(sparsity), sparse(2), sparse(2))
            if first is not None and draw(st.booleans()):
                masks = first
            first = masks
            name = f"({s[1:-1]} {agent})"
            actions.append(GroundAction(name, s[1:-1].split()[0], (), agent, s, *masks))
    changed = 0
    for a in actions:
        changed |= a.add | a.delete
    full = (1 << atoms) - 1
    names = tuple(f"(p{i})" for i in range(atoms))
    return GroundTask.build(
        "t", names, tuple(actions), draw(mask), 0, 0, (), AGENTS, full & ~changed
    )


@st.composite
def task_and_goal(draw, choice: bool = True):
    net = draw(networks(max_steps=7, choice=choice))
    goal = Goal(
        "g", net, tuple((draw(st.booleans()), f"(p{i})") for i in range(draw(st.integers(0, 3))))
    )
    bank = build_bank(GoalSet((goal,)), [f"(x{i})" for i in range(draw(st.integers(0, 2)))])
    return draw(tasks(bank.vocab.steps)), bank.goals[0]


def _same_check(task, goal, limit: int, samples: int, seed: int) -> CheckResult:
    r1, r2 = np.random.default_rng(seed), np.random.default_rng(seed)
    new = check_executable(task, goal, limit, samples, r1)
    old = reference_check_executable(task, goal, limit, samples, r2)
    assert fields(new) == fields(old)
    assert r1.bit_generator.state == r2.bit_generator.state  # the compile shares the rng
    return new


# -- executability ------------------------------------------------------------------------


@settings(max_examples=300, deadline=None)
@given(task_and_goal(), st.sampled_from([1, 4, 30, 10**6]), st.integers(0, 3))
def test_random_checks_equal_the_reference(tg, limit, seed) -> None:
    task, goal = tg
    _same_check(task, goal, limit, 5, seed)


@settings(max_examples=100, deadline=None)
@given(task_and_goal(choice=False), st.integers(0, 3))
def test_random_fast_goals_equal_the_reference(tg, seed) -> None:
    task, goal = tg
    _same_check(task, goal, 10**6, 5, seed)


@pytest.mark.parametrize("limit", [200_000, 1000, 60])
def test_domain_checks_equal_the_reference(kitchen, furniture, limit) -> None:
    for dom in (kitchen, furniture):
        rng1, rng2 = np.random.default_rng(0), np.random.default_rng(0)
        got = []
        for g in dom.bank.goals:
            got.append(check_executable(dom.task, g, limit, 20, rng1))
            ref = reference_check_executable(dom.task, g, limit, 20, rng2)
            assert fields(got[-1]) == fields(ref)
            assert rng1.bit_generator.state == rng2.bit_generator.state
        assert all(r.ok for r in got)
        assert all(r.exact for r in got) == (limit == 200_000 or dom is furniture)


@pytest.mark.parametrize("spec", ["not_executable.yaml", "condition_unmet.yaml"])
def test_bad_specs_fail_as_the_reference_does(root, spec) -> None:
    from cdp_symbolic.compiler.pipeline import load

    dom = load(root / "domains" / "kitchen", BAD / spec)
    got = [_same_check(dom.task, g, 200_000, 20, 0) for g in dom.bank.goals]
    assert not all(r.ok for r in got)


def test_goals_wider_than_a_packed_row_take_the_ordered_search() -> None:
    steps = [f"(s{i})" for i in range(70)]
    goal = build_bank(GoalSet((Goal("g", chain(*steps)),))).goals[0]
    acts = tuple(GroundAction(f"({s[1:-1]} human)", "s", (), "human", s, 0, 0, 0, 0) for s in steps)
    task = GroundTask.build("t", ("(p0)",), acts, 0, 0, 0, (), ("human",), 1)
    assert pack_moves(task, goal.vocab, range(70), goal.bits, task.init) is None
    assert _same_check(task, goal, 10**6, 5, 0).states == 71


# -- the fast forms against the one definition ---------------------------------------------


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_joint_masks_are_is_open_and_the_successor(kitchen, data) -> None:
    task, vocab = kitchen.task, kitchen.bank.vocab
    a = data.draw(st.integers(0, len(task.actions) - 1))
    act, bit = task.actions[a], vocab.index[task.actions[a].step]
    state = data.draw(st.integers(0, (1 << len(task.atoms)) - 1))
    if data.draw(st.booleans()):  # mostly applicable, but for a few flipped atoms
        flips = data.draw(st.integers(0, (1 << len(task.atoms)) - 1))
        flips &= data.draw(st.integers(0, (1 << len(task.atoms)) - 1))
        state = ((state | act.pre_pos) & ~act.pre_neg) ^ (flips & (act.pre_pos | act.pre_neg))
    done = data.draw(st.integers(0, (1 << len(vocab)) - 1))
    if data.draw(st.booleans()):
        done &= ~(1 << bit)
    care, want, keep, add = joint_masks(task, vocab, a)
    key = joint_key(task, state, done)
    assert (key & care == want) == is_open(task, vocab, state, done, a)
    assert (key & keep) | add == joint_key(task, task.successor(state, a), done | (1 << bit))


@settings(max_examples=200, deadline=None)
@given(task_and_goal(), st.data())
def test_packed_moves_are_is_open_and_the_successor(tg, data) -> None:
    task, goal = tg
    actions = [i for i, act in enumerate(task.actions) if goal.vocab.index[act.step] in goal.bits]
    moves = pack_moves(task, goal.vocab, actions, goal.bits, task.init)
    assert moves is not None
    # a pair of the search: derived atoms follow their step, the rest is free
    done = sum(1 << b for b in goal.bits if data.draw(st.booleans()))
    state = task.init
    for a in moves.atoms:
        state = state & ~(1 << a) | (data.draw(st.booleans()) << a)
    n = len(moves.atoms)
    for a, (col, value) in moves.derived.items():
        if done >> goal.bits[col - n] & 1:
            state = state & ~(1 << a) | (value << a)
    row = moves.pack(state, done)
    assert moves.unpack(row) == (state, done)
    rows = np.full(len(actions), row, np.uint64)
    idx = np.arange(len(actions))
    opened, after = moves.open(rows, idx), moves.apply(rows, idx)
    for k, a in enumerate(actions):
        assert opened[k] == is_open(task, goal.vocab, state, done, a)
        if opened[k]:
            bit = goal.vocab.index[task.actions[a].step]
            assert moves.unpack(after[k]) == (task.successor(state, a), done | (1 << bit))


@settings(max_examples=200, deadline=None)
@given(networks(max_steps=8), st.data())
def test_enabled_after_and_enabled_rows_are_enabled(net, data) -> None:
    goal = build_bank(GoalSet((Goal("g", net),))).goals[0]
    local = [data.draw(st.integers(0, (1 << len(goal.bits)) - 1)) for _ in range(4)]
    rows = goal.enabled_rows(np.array(local, np.uint64))
    for r, d in enumerate(local):
        done = sum(1 << b for j, b in enumerate(goal.bits) if d >> j & 1)
        en = goal.enabled_mask(done)
        assert en == sum(1 << b for b in goal.enabled(done))
        assert rows[r].tolist() == [bool(en >> b & 1) for b in goal.bits]
        for bit in goal.bits:
            assert goal.enabled_after(en, done, bit) == goal.enabled_mask(done | (1 << bit))


def test_enabled_after_follows_sampled_linearizations(kitchen) -> None:
    rng = np.random.default_rng(1)
    for g in kitchen.bank.goals:
        done, en = 0, g.enabled_mask(0)
        for b in sample_sequence(g, rng):
            en, done = g.enabled_after(en, done, b), done | (1 << b)
            assert en == g.enabled_mask(done)


# -- distinctiveness ------------------------------------------------------------------------


def test_domain_distinctiveness_equals_the_reference(kitchen, furniture) -> None:
    for dom in (kitchen, furniture):
        new = distinct.distinctiveness(dom.bank, max_states=500_000)
        assert distinct_fields(new) == distinct_fields(
            reference_distinctiveness(dom.bank, max_states=500_000)
        )
    subset = [0, 3, 14, 19]
    new = distinct.distinctiveness(kitchen.bank, subset)
    assert distinct_fields(new) == distinct_fields(reference_distinctiveness(kitchen.bank, subset))


def test_the_state_limit_is_the_reference_one(kitchen) -> None:
    errors = []
    for run in (distinct.distinctiveness, reference_distinctiveness):
        with pytest.raises(CdpInputError) as err:
            run(kitchen.bank, max_states=5000)
        errors.append(str(err.value))
    assert errors[0] == errors[1]


@settings(max_examples=150, deadline=None)
@given(st.lists(networks(max_steps=6), min_size=1, max_size=4))
def test_random_distinctiveness_equals_the_reference(nets) -> None:
    bank = build_bank(GoalSet(tuple(Goal(f"g{i}", n) for i, n in enumerate(nets))))
    assert distinct_fields(distinct.distinctiveness(bank)) == distinct_fields(
        reference_distinctiveness(bank)
    )
