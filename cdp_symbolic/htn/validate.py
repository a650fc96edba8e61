"""Static checks of CC-HTN goals against the grounded PDDL task (SPEC §2).

Each problem is a :class:`CdpInputError` at the spec's ``file:line`` with a
did-you-mean hint where one is obvious. The semantic (executability) check lives in
``policies.checks`` since it needs the policy bank.
"""

from __future__ import annotations

from cdp_symbolic.errors import CdpInputError, suggest
from cdp_symbolic.grounding.task import GroundTask
from cdp_symbolic.htn.model import Goal, GoalSet, Node, NodeKind


def _err(node: Node | Goal, msg: str, hint: str | None = None) -> CdpInputError:
    w = node.where
    return CdpInputError(msg, path=w.path, line=w.line, col=w.col, hint=hint)


def _a(word: str) -> str:
    return ("an " if word[:1].lower() in "aeiou" else "a ") + word


def check_step(task: GroundTask, node: Node, goal: str) -> None:
    """One step against the schemas, objects and types of the task."""
    text = str(node.step)
    name, *args = text[1:-1].split()
    trail = f"goal {goal!r}: step {text}"
    sig = task.signature(name)
    if sig is None:
        raise _err(
            node,
            f"{trail}: unknown action {name!r}",
            suggest(name, [s.name for s in task.signatures]),
        )
    types = sig.step_types
    if len(args) != len(types):
        want = " ".join(
            f"?{p} - {t}"
            for i, (p, t) in enumerate(zip(sig.params, sig.types, strict=True))
            if i != sig.agent_pos
        )
        raise _err(
            node,
            f"{trail}: {name} takes {len(types)} argument(s) ({want}) besides the "
            f"agent, found {len(args)}",
        )
    for arg, typ in zip(args, types, strict=True):
        otype = task.object_type(arg)
        if otype is None:
            cands = [
                f"({name} {' '.join(o if a == arg else a for a in args)})"
                for o, t in task.objects
                if task.is_subtype(t, typ)
            ]
            hint = suggest(text, cands)
            raise _err(
                node,
                f"{trail}: unknown object {arg!r}",
                hint or suggest(arg, [o for o, _ in task.objects]),
            )
        if not task.is_subtype(otype, typ):
            raise _err(node, f"{trail}: {arg!r} is {_a(otype)}, expected {_a(typ)}")
    if not task.agents_for(text):
        raise _err(
            node,
            f"{trail}: no agent can perform this step (no ground action "
            "survives the static preconditions and reachability)",
            suggest(text, list(task.steps)),
        )


def check_goal(task: GroundTask, goal: Goal) -> None:
    seen: dict[str, Node] = {}
    for node in goal.htn.walk():
        if node.kind is NodeKind.STEP:
            if node.step in seen:
                first = seen[str(node.step)].where
                raise _err(
                    node,
                    f"goal {goal.name!r}: step {node.step} appears twice "
                    f"(first at line {first.line})",
                )
            seen[str(node.step)] = node
            check_step(task, node, goal.name)
        elif not node.children:
            raise _err(node, f"goal {goal.name!r}: empty {node.kind.value}")
    ids = [n.id for n in goal.htn.walk() if n.id]
    dup = next((i for i in ids if ids.count(i) > 1), None)
    if dup:
        raise _err(goal, f"goal {goal.name!r}: node id {dup!r} is used twice")
    wheres = (*goal.condition_where, *(goal.where,) * len(goal.condition))
    for (_, atom), w in zip(goal.condition, wheres, strict=False):
        if task.atom_index(atom) is None:
            raise CdpInputError(
                f"goal {goal.name!r}: condition atom {atom} can never be true "
                "(unknown or unreachable)",
                path=w.path,
                line=w.line,
                col=w.col,
                hint=suggest(atom, list(task.atoms)),
            )


def check_goals(task: GroundTask, goals: GoalSet) -> None:
    """Raise the first static problem of any goal."""
    for goal in goals.goals:
        check_goal(task, goal)
