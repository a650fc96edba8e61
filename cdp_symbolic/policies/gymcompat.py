"""pddlgym compatibility: schemas whose parameters overlap, and the actions it would drop.

pddlgym (0.0.7) never grounds an action whose arguments repeat an object
(``LiteralActionSpace._compute_all_ground_literals`` skips them), so a schema with
two non-agent parameters of overlapping types (equal, or one a subtype of the other)
has ground actions that exist in our task and not in pddlgym's. That is only a
warning while no spec uses such an action; a spec step that is one is refused.
"""

from __future__ import annotations

from dataclasses import dataclass

from cdp_symbolic.errors import CdpInputError, Location
from cdp_symbolic.grounding.task import GroundTask
from cdp_symbolic.htn.model import NodeKind
from cdp_symbolic.policies.bank import PolicyBank


@dataclass(frozen=True, slots=True)
class Overlap:
    """One schema with non-agent parameters of overlapping types."""

    schema: str
    params: tuple[tuple[str, str], ...]  # the (name, type) pairs that overlap
    dropped: tuple[str, ...]  # its ground actions with a repeated argument

    def describe(self) -> str:
        pairs = " and ".join(f"?{p.lstrip('?')} - {t}" for p, t in self.params)
        shown = ", ".join(self.dropped[:3]) + (", ..." if len(self.dropped) > 3 else "")
        return (
            f"schema {self.schema}: parameters {pairs} have overlapping types; pddlgym "
            f"drops the ground actions of its {len(self.dropped)} steps with a repeated "
            f"argument" + (f" ({shown})" if self.dropped else "")
        )


@dataclass(frozen=True, slots=True)
class GymCompat:
    overlaps: tuple[Overlap, ...]
    used: tuple[tuple[str, str, Location], ...]  # (goal, step, where) of spec steps dropped

    def describe(self) -> str:
        if not self.overlaps:
            return "compatible"
        n = sum(len(o.dropped) for o in self.overlaps)
        names = ", ".join(o.schema for o in self.overlaps)
        return (
            f"warning: {len(self.overlaps)} schemas with overlapping parameter types "
            f"({names}); pddlgym drops {n} of their steps (a repeated argument), "
            "used by no spec"
        )

    def warnings(self) -> tuple[str, ...]:
        return tuple(f"warning: {o.describe()}; no spec uses them" for o in self.overlaps)

    def refuse(self) -> None:
        """Raise for the first spec step that pddlgym would not have (exit 2, path:line)."""
        if not self.used:
            return
        goal, step, where = self.used[0]
        o = next(o for o in self.overlaps if step in o.dropped)
        more = f" (and {len(self.used) - 1} more such steps)" if len(self.used) > 1 else ""
        raise CdpInputError(
            f"goal {goal!r}: step {step} repeats an argument, and pddlgym drops such ground "
            f"actions: {o.describe()}{more}",
            path=where.path,
            line=where.line,
            col=where.col,
            hint="give the parameters disjoint types (README: no overlapping parameter types)",
        )


def _overlapping(task: GroundTask, a: str, b: str) -> bool:
    return task.is_subtype(a, b) or task.is_subtype(b, a)


def check_gym_compat(task: GroundTask, bank: PolicyBank) -> GymCompat:
    """Every schema with overlapping non-agent parameter types, and spec steps it drops."""
    overlaps = []
    dropped_steps: set[str] = set()
    for sig in task.signatures:
        free = [
            (p, t)
            for i, (p, t) in enumerate(zip(sig.params, sig.types, strict=True))
            if i != sig.agent_pos
        ]
        pairs = [
            (x, y)
            for k, x in enumerate(free)
            for y in free[k + 1 :]
            if _overlapping(task, x[1], y[1])
        ]
        if not pairs:
            continue
        params = tuple(dict.fromkeys(p for pair in pairs for p in pair))
        dropped = tuple(
            a.step for a in task.actions if a.schema == sig.name and len(set(a.args)) != len(a.args)
        )
        dropped = tuple(dict.fromkeys(dropped))
        dropped_steps.update(dropped)
        overlaps.append(Overlap(sig.name, params, dropped))
    used = []
    for g in bank.goals:
        for n in g.goal.htn.walk():
            if n.kind is NodeKind.STEP and n.step in dropped_steps:
                used.append((g.name, str(n.step), n.where))
    return GymCompat(tuple(overlaps), tuple(used))
