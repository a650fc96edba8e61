"""Wrong steps never cause dead ends: a static proof, with sampling where it does not apply.

The requirement (SPEC §2): whatever applicable steps the robot takes, wrong ones
included, the human can still finish the goal. The proof has two parts.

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
and the end state satisfies the condition. Goals the proof does not cover are checked
by :func:`~cdp_symbolic.policies.checks.check_no_dead_ends` (sampled), and the
result says which and why.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace

import numpy as np

from cdp_symbolic.grounding.task import GroundTask, iter_bits
from cdp_symbolic.htn.model import Node, NodeKind
from cdp_symbolic.policies.bank import GoalBank, PolicyBank
from cdp_symbolic.policies.checks import CheckResult, check_no_dead_ends

Path = tuple[tuple[int, int, NodeKind], ...]  # (node id, child index, kind) from the root


@dataclass(frozen=True, slots=True)
class DeadEnds:
    """The outcome for every goal: proved, or sampled (with the reason the proof failed)."""

    proved: tuple[str, ...]
    uncovered: tuple[tuple[str, str], ...]  # (goal, why the proof does not apply)
    sampled: tuple[CheckResult, ...]
    samples: int
    skipped: str = ""

    @property
    def failures(self) -> tuple[CheckResult, ...]:
        return tuple(r for r in self.sampled if not r.ok)

    def describe(self) -> str:
        if self.skipped:
            return f"skipped ({self.skipped})"
        sampled = f"passed ({self.samples} samples per goal)"
        if not self.uncovered:
            return "proved"
        if not self.proved:
            return sampled
        return (
            f"proved for {len(self.proved)} goals, {sampled} for the "
            f"{len(self.uncovered)} the proof does not cover"
        )

    def uncovered_lines(self) -> list[str]:
        return [f"{goal}: {why}" for goal, why in self.uncovered]


def check_dead_ends(
    task: GroundTask, bank: PolicyBank, rng: np.random.Generator, samples: int, robot: str = "robot"
) -> DeadEnds:
    """Prove every goal free of dead ends, sampling the goals the proof does not cover."""
    if robot not in task.agents:
        return DeadEnds((), (), (), samples, skipped=f"no {robot} agent")
    domain_why = monotone_violation(task)
    proved, uncovered, sampled = [], [], []
    for g in bank.goals:
        why = domain_why or order_violation(task, g)
        if why is None:
            proved.append(g.name)
            continue
        uncovered.append((g.name, why))
        sampled.append(check_no_dead_ends(task, g, rng, samples, robot))
    return DeadEnds(tuple(proved), tuple(uncovered), tuple(sampled), samples)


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
