"""Wrong steps never cause dead ends: a static proof, else an exhaustive search.

The requirement (SPEC §2): whatever applicable steps the robot takes, wrong ones
included, the human can still finish the goal. The static proof has two parts.

- *Monotone domain* (one check for the task): no ground action deletes an atom that
  an action of another step needs, or adds an atom that an action of another step
  forbids. Then a precondition, once true, stays true until its own step is done,
  and a negative precondition never becomes false.
- *Order* (per goal, per choice-free variant): every positive precondition of every
  action of every step (whoever does it) holds initially or is added, by every
  agent's action, by a step ordered before it in every linearization; no negative
  precondition is initially false or made false by a step of the goal; every
  positive condition atom holds initially or is added by a step of the goal and no
  action deletes it; no action adds a negative condition atom.

Together: every step of the goal is applicable when it is due, in any joint history,
and the end state satisfies the condition.

A goal the proof does not cover is searched exhaustively (:func:`search_dead_ends`):
breadth-first over every *position* of an episode, a (PDDL state, done-set, whose
turn) triple, from the initial state with the human to move, as
:func:`~cdp_symbolic.scenarios.collab.run_episode` plays: the human does an enabled
step of the goal; the robot does any open move (:func:`~cdp_symbolic.policies.moves.
open_moves`: wrong steps included) or passes. At every position where the goal is
complete the condition must hold; everywhere else the human must have an enabled
step, and every enabled step must be applicable for the human. The first failure
found is a shortest counterexample (fewest turns, a pass counting as a turn). The
search visits at most :data:`DEAD_END_LIMIT` positions per goal; past that bound the
goal is *unproved* and the compile refuses it, unless ``--allow-unproved`` accepts it
on sampled histories (:func:`~cdp_symbolic.policies.checks.check_no_dead_ends`), and
its check line says ``unproved: sampled N``.
"""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace

import numpy as np

from cdp_symbolic.grounding.task import GroundTask, iter_bits
from cdp_symbolic.htn.model import Node, NodeKind
from cdp_symbolic.policies.bank import GoalBank, PolicyBank
from cdp_symbolic.policies.checks import (
    CheckResult,
    check_no_dead_ends,
    unmet_condition,
    unmet_preconditions,
)
from cdp_symbolic.policies.moves import joint_key, joint_masks
from cdp_symbolic.types import DoneSet, State

Path = tuple[tuple[int, int, NodeKind], ...]  # (node id, child index, kind) from the root

DEAD_END_LIMIT = 200_000
"""Positions (state, done-set, whose turn) the exhaustive dead-end search visits per
goal; a goal whose search goes past it is unproved (refused without ``--allow-unproved``)."""

SEARCH_UNIT = "positions (state, done-set, turn)"


@dataclass(frozen=True, slots=True)
class DeadEnds:
    """The outcome for every goal: proved statically, proved by the exhaustive search,
    or unproved (past the search's bound: sampled, or refused)."""

    proved: tuple[str, ...]
    uncovered: tuple[tuple[str, str], ...]  # (goal, why the static proof does not apply)
    searched: tuple[CheckResult, ...]  # the uncovered goals the search proved
    sampled: tuple[CheckResult, ...]  # the unproved goals, sampled (--allow-unproved)
    failures: tuple[CheckResult, ...]  # dead ends found, and unproved goals refused
    samples: int
    limit: int = DEAD_END_LIMIT
    skipped: str = ""

    def describe(self) -> str:
        if self.skipped:
            return f"skipped ({self.skipped})"
        if not self.uncovered:
            return "proved"
        parts = []
        if self.sampled:
            parts.append(
                f"unproved: sampled {self.samples} joint histories for "
                f"{_goals(len(self.sampled))} past the search bound ({self.limit:,} "
                f"{SEARCH_UNIT})"
            )
        if self.proved:
            parts.append(f"proved statically for {_goals(len(self.proved))}")
        if self.searched:
            most = max(r.states for r in self.searched)
            parts.append(
                f"proved by exhaustive search for {_goals(len(self.searched))} (at most "
                f"{most:,} of {self.limit:,} {SEARCH_UNIT})"
            )
        return "; ".join(parts) if parts else "failed"

    def uncovered_lines(self) -> list[str]:
        return [f"{goal}: {why}" for goal, why in self.uncovered]


def _goals(n: int) -> str:
    return f"{n} goal{'' if n == 1 else 's'}"


def check_dead_ends(
    task: GroundTask,
    bank: PolicyBank,
    rng: np.random.Generator,
    samples: int,
    robot: str = "robot",
    *,
    human: str = "human",
    limit: int | None = None,
    allow_unproved: bool = False,
) -> DeadEnds:
    """Prove every goal free of dead ends: statically, else by the exhaustive search.

    A goal whose search passes ``limit`` positions is a failure, unless
    ``allow_unproved``: then ``samples`` sampled histories check it (and a dead end
    they find is still a failure). ``limit`` defaults to :data:`DEAD_END_LIMIT`."""
    limit = DEAD_END_LIMIT if limit is None else limit
    if robot not in task.agents:
        return DeadEnds((), (), (), (), (), samples, limit, skipped=f"no {robot} agent")
    domain_why = monotone_violation(task)
    proved, uncovered = [], []
    searched: list[CheckResult] = []
    sampled: list[CheckResult] = []
    failures: list[CheckResult] = []
    for g in bank.goals:
        why = domain_why or order_violation(task, g)
        if why is None:
            proved.append(g.name)
            continue
        uncovered.append((g.name, why))
        res = search_dead_ends(task, g, limit, robot, human)
        if res is not None:
            (searched if res.ok else failures).append(res)
        elif allow_unproved:
            res = check_no_dead_ends(task, g, rng, samples, robot, human)
            sampled.append(res)
            if not res.ok:
                failures.append(res)
        else:
            failures.append(_unproved(g.name, why, limit, samples))
    return DeadEnds(
        tuple(proved),
        tuple(uncovered),
        tuple(searched),
        tuple(sampled),
        tuple(failures),
        samples,
        limit,
    )


def _unproved(goal: str, why: str, limit: int, samples: int) -> CheckResult:
    return CheckResult(
        goal,
        False,
        True,
        limit,
        reason=(
            f"no proof that wrong robot steps cannot cause a dead end: the static proof "
            f"does not apply ({why}) and the exhaustive search went past its bound of "
            f"{limit:,} {SEARCH_UNIT}; --allow-unproved accepts the goal on {samples} "
            "sampled histories"
        ),
    )


def search_dead_ends(
    task: GroundTask,
    goal: GoalBank,
    limit: int = DEAD_END_LIMIT,
    robot: str = "robot",
    human: str = "human",
) -> CheckResult | None:
    """The exhaustive dead-end search of ``goal`` (see the module docstring): its result
    (a shortest counterexample when it fails), or None past ``limit`` positions.

    A position is one ``int``: the joint key (:func:`joint_key`) shifted left by one,
    and the low bit set when the robot is to move.
    """
    vocab, names, shift = goal.vocab, goal.vocab.steps, len(task.atoms)
    atoms = (1 << shift) - 1
    human_moves = {}
    for b in goal.bits:
        a = task.step_action(human, names[b])
        human_moves[b] = None if a is None else (*joint_masks(task, vocab, a), a)
    # the robot's moves: is_open and the successor as joint-key masks (moves.joint_masks,
    # tested against open_moves), looked up among the applicable actions
    robot_moves = {
        i: (*joint_masks(task, vocab, i), (robot, act.step))
        for i, act in enumerate(task.actions)
        if act.agent == robot
    }
    start = joint_key(task, task.init, DoneSet(0)) << 1
    parent: dict[int, tuple[int, tuple[str, str] | None] | None] = {start: None}
    queue = deque([start])

    def failed(
        pos: int, reason: str, last: tuple[str, str] | None = None, unmet: tuple[str, ...] = ()
    ) -> CheckResult:
        turns = [last] if last else []
        while (up := parent[pos]) is not None:
            pos, turn = up
            if turn is not None:  # None: the robot passed
                turns.append(turn)
        return CheckResult(
            goal.name, False, True, len(parent), tuple(reversed(turns)), reason, unmet, SEARCH_UNIT
        )

    while queue:
        pos = queue.popleft()
        node, robot_turn = pos >> 1, pos & 1
        state, done = State(node & atoms), DoneSet(node >> shift)
        if goal.is_complete(done):
            if not _condition_holds(task, goal, state):
                unmet = unmet_condition(task, goal, state)
                return failed(pos, "dead end: goal condition unreachable", unmet=unmet)
            continue
        found: list[tuple[int, tuple[str, str] | None]] = []
        if robot_turn:
            found.append((node << 1, None))  # the robot passes
            for i in task.applicable(state):
                move = robot_moves.get(i)
                if move is not None and node & move[0] == move[1]:
                    found.append((((node & move[2]) | move[3]) << 1, move[4]))
        else:
            enabled = goal.enabled(done)
            if not enabled:
                return failed(pos, "dead end: no step of the goal is left to take")
            for b in enabled:
                move = human_moves[b]
                if move is None:
                    return failed(pos, "dead end: the human cannot do the step", (human, names[b]))
                care, want, keep, add, a = move
                if node & care != want:
                    unmet = unmet_preconditions(task, task.actions[a], state)
                    return failed(pos, "dead end: step not applicable", (human, names[b]), unmet)
                found.append(((((node & keep) | add) << 1) | 1, (human, names[b])))
        for nxt, turn in found:
            if nxt not in parent:
                parent[nxt] = (pos, turn)
                queue.append(nxt)
        if len(parent) > limit:
            return None
    return CheckResult(goal.name, True, True, len(parent), unit=SEARCH_UNIT)


def _condition_holds(task: GroundTask, goal: GoalBank, state: State) -> bool:
    return not unmet_condition(task, goal, state)


def monotone_violation(task: GroundTask) -> str | None:
    """Why the domain is not monotone (the first offending action), or None."""
    needs: dict[int, set[str]] = {}
    forbids: dict[int, set[str]] = {}
    for a in task.actions:
        for i in iter_bits(a.pre_pos):
            needs.setdefault(i, set()).add(a.step)
        for i in iter_bits(a.pre_neg):
            forbids.setdefault(i, set()).add(a.step)
    for a in task.actions:
        for i in iter_bits(a.delete & ~a.add):
            others = needs.get(i, set()) - {a.step}
            if others:
                return (
                    f"the domain is not monotone: {a.name} deletes {task.atoms[i]}, "
                    f"which {min(others)} needs"
                )
        for i in iter_bits(a.add):
            others = forbids.get(i, set()) - {a.step}
            if others:
                return (
                    f"the domain is not monotone: {a.name} adds {task.atoms[i]}, "
                    f"which {min(others)} forbids"
                )
    return None


MAX_VARIANTS = 2000


def order_violation(task: GroundTask, goal: GoalBank) -> str | None:
    """Why the order part of the proof fails for ``goal``, or None when it holds.

    A network with choices is proved one choice-free variant (one child per choice)
    at a time, up to MAX_VARIANTS of them.
    """
    variants = _variants(goal.goal.htn)
    for k, root in enumerate(variants):
        if k == MAX_VARIANTS:
            return f"more than {MAX_VARIANTS} choice resolutions (the proof stops there)"
        why = _order_violation(task, goal, root)
        if why is not None:
            return why + (f" (choice resolution {k + 1})" if goal.goal.htn.has_choice() else "")
    return None


def _variants(n: Node) -> Iterator[Node]:
    """The choice-free networks of ``n``: every way to keep one child of each choice."""
    if n.kind is NodeKind.STEP:
        yield n
    elif n.kind is NodeKind.CHOICE:
        for c in n.children:
            yield from _variants(c)
    else:
        for kids in itertools.product(*(list(_variants(c)) for c in n.children)):
            yield replace(n, children=tuple(kids))


def _order_violation(task: GroundTask, goal: GoalBank, root: Node) -> str | None:
    paths = _paths(root)
    acts = {
        s: [
            task.actions[i]
            for ag in task.agents_for(s)
            if (i := task.step_action(ag, s)) is not None
        ]
        for s in paths
    }
    for s, a in acts.items():
        if not a:
            return f"no agent has an action for {s}"
    # atom -> the goal's steps whose every action adds it
    adders: dict[int, list[str]] = {}
    for s, a in acts.items():
        both = ~0
        for act in a:
            both &= act.add
        for i in iter_bits(both & ((1 << len(task.atoms)) - 1)):
            adders.setdefault(i, []).append(s)
    adds = {s: _union(act.add for act in a) for s, a in acts.items()}
    for s, a in acts.items():
        others_add = _union(m for t, m in adds.items() if t != s)
        for act in a:
            for i in iter_bits(act.pre_pos & ~task.init):
                if not any(t != s and _precedes(paths[t], paths[s]) for t in adders.get(i, ())):
                    return (
                        f"precondition {task.atoms[i]} of {act.name} is not added by a "
                        "step ordered before it"
                    )
            bad = act.pre_neg & (task.init | others_add)
            if bad:
                atom = task.atoms[next(iter_bits(bad))]
                return f"negative precondition (not {atom}) of {act.name} can be false"
    every_add = 0
    for i, steps in adders.items():
        if steps:
            every_add |= 1 << i
    deleted = 0
    added = 0
    for act in task.actions:
        deleted |= act.delete & ~act.add
        added |= act.add
    for positive, atom in goal.goal.condition:
        i = task.atom_index(atom)
        if i is None:
            return f"condition atom {atom} is not an atom of the task"
        if positive and not ((task.init | every_add) >> i) & 1:
            return f"condition atom {atom} is not added by every agent's action of a goal step"
        if positive and (deleted >> i) & 1:
            return f"condition atom {atom} can be deleted by an action"
        if not positive and (added >> i) & 1:
            return f"negative condition (not {atom}) can be made false by an action"
    return None


def _union(masks: Iterable[int]) -> int:
    out = 0
    for m in masks:
        out |= m
    return out


def _paths(root: Node) -> dict[str, Path]:
    """step -> the (node, child index, kind) path to it from the root."""
    out: dict[str, Path] = {}
    todo: list[tuple[Node, Path]] = [(root, ())]
    while todo:
        n, path = todo.pop()
        if n.kind is NodeKind.STEP:
            out[str(n.step)] = path
            continue
        for k, c in enumerate(n.children):
            todo.append((c, (*path, (id(n), k, n.kind))))
    return out


def _precedes(pt: Path, ps: Path) -> bool:
    """In a choice-free network: is t before s in every linearization?"""
    for (nt, it, kind), (ns, is_, _) in zip(pt, ps, strict=False):
        if nt != ns:
            break
        if it != is_:
            return kind is NodeKind.CHAIN and it < is_
    return False
