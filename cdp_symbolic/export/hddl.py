"""CC-HTN goals as HDDL (unified-planning's ``model.htn``), one domain + problem per goal.

The mapping (``docs/ecosystem.md``):

- every composite node (chain, clique, choice) is a compound task ``t_<path>`` with no
  parameters; the goal's root is ``achieve_<goal>``, the problem's initial task network;
- a chain is one method with ``:ordered-subtasks``;
- an interleaving clique is one method with ``:subtasks`` and no ordering (a partial
  order: the children's own subtasks may interleave, as in a partial-order HTN);
- a choice is one method per alternative, whose one subtask is the alternative (its
  step, or its compound task);
- a non-interleaving clique (each child one uninterrupted block) is one method per
  order of its children, each totally ordered: a decomposition planner then cannot
  interleave two blocks. Past :data:`MAX_BLOCK_ORDERS` orders this is refused
  (:class:`CdpInputError`);
- a step is the primitive subtask of its ground action with the acting agent
  (default ``human``) as the agent argument.

Subtask ids are ``s<k>`` (an id equal to an action name breaks UP's HDDL reader).
unified-planning 1.3 writes and reads HDDL with ``PDDLWriter`` / ``PDDLReader``
(they switch to HDDL on a ``HierarchicalProblem``; there is no separate HDDL class).
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass
from typing import Any

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.htn.model import Goal, Node, NodeKind

MAX_BLOCK_ORDERS = 720
"""Methods one non-interleaving clique may expand into (its children's orders, k!)."""


@dataclass(frozen=True, slots=True)
class HddlGoal:
    """One goal written out: file names, texts and the problem they came from."""

    goal: str
    slug: str
    domain_text: str
    problem_text: str
    problem: Any  # unified_planning.model.htn.HierarchicalProblem


def slug(name: str) -> str:
    """A PDDL name for a goal: lower case, runs of other characters as ``_``."""
    s = re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_")
    return s if s and s[0].isalpha() else f"g_{s}"


def _block_orders(node: Node, goal: str) -> int:
    n = math.factorial(len(node.children))
    if n > MAX_BLOCK_ORDERS:
        raise CdpInputError(
            f"goal {goal!r}: a non-interleaving clique of {len(node.children)} children "
            f"needs {n:,} HDDL methods (one per order); at most {MAX_BLOCK_ORDERS} are "
            "written",
            path=node.where.path,
            line=node.where.line,
            col=node.where.col,
        )
    return n


class _Builder:
    def __init__(self, task: Any, up_problem: Any, agent: str) -> None:
        self.task = task
        self.up = up_problem
        self.agent = agent

    def primitive(self, step: str) -> tuple[Any, tuple[Any, ...]]:
        """The UP action and object arguments of ``step`` done by ``self.agent``."""
        idx = self.task.step_action(self.agent, step)
        if idx is None:
            raise CdpInputError(
                f"step {step} has no ground action for agent {self.agent!r}", path="--agent"
            )
        ga = self.task.actions[idx]
        return self.up.action(ga.schema), tuple(self.up.object(a) for a in ga.args)

    def build(self, goal: Goal, domain_name: str) -> Any:
        from unified_planning.model.htn import HierarchicalProblem, Method, Subtask, Task

        hp = HierarchicalProblem(
            f"{domain_name}-{slug(goal.name)}", environment=self.up.environment
        )
        for f in self.up.fluents:
            hp.add_fluent(f, default_initial_value=False)
        for o in self.up.all_objects:
            hp.add_object(o)
        for a in self.up.actions:
            hp.add_action(a)
        for fl, v in self.up.explicit_initial_values.items():
            hp.set_initial_value(fl, v)
        for positive, atom in goal.condition:
            name, *args = atom[1:-1].split()
            expr = self.up.fluent(name)(*(self.up.object(a) for a in args))
            hp.add_goal(expr if positive else ~expr)

        tasks: dict[int, Any] = {}  # id(node) -> Task

        def task_of(node: Node, path: str) -> Any:
            t = Task("achieve_" + slug(goal.name) if path == "" else f"t{path}_{node.kind.value}")
            hp.add_task(t)
            tasks[id(node)] = t
            return t

        def ref(node: Node, path: str) -> tuple[Any, tuple[Any, ...]]:
            if node.kind is NodeKind.STEP:
                return self.primitive(str(node.step))
            return task_of(node, path), ()

        def networks(node: Node, path: str) -> list[tuple[list[tuple[Any, tuple]], bool]]:
            """The alternative (subtasks, ordered?) networks of a node's task."""
            kids = [ref(c, f"{path}_{i}") for i, c in enumerate(node.children)]
            if node.kind is NodeKind.CHAIN:
                return [(kids, True)]
            if node.kind is NodeKind.CLIQUE and node.interleave:
                return [(kids, False)]
            if node.kind is NodeKind.CLIQUE:
                _block_orders(node, goal.name)
                return [
                    ([kids[i] for i in p], True) for p in itertools.permutations(range(len(kids)))
                ]
            return [([k], True) for k in kids]

        pending = [(goal.htn, "")]
        root = goal.htn
        if root.kind is NodeKind.STEP:
            t = task_of(root, "")
            m = Method(f"m_{slug(goal.name)}")
            m.set_task(t)
            act, args = self.primitive(str(root.step))
            m.add_subtask(Subtask(act, *args, ident="s0"))
            hp.add_method(m)
            pending = []
        else:
            task_of(root, "")
        while pending:
            node, path = pending.pop(0)
            t = tasks[id(node)]
            for k, (subs, ordered) in enumerate(networks(node, path)):
                m = Method(f"m{path or '_root'}_{node.kind.value}_{k}")
                m.set_task(t)
                made = [Subtask(task, *args, ident=f"s{i}") for i, (task, args) in enumerate(subs)]
                for s in made:
                    m.add_subtask(s)
                if ordered and len(made) > 1:
                    m.set_ordered(*made)
                hp.add_method(m)
            pending.extend(
                (c, f"{path}_{i}")
                for i, c in enumerate(node.children)
                if c.kind is not NodeKind.STEP
            )
        hp.task_network.add_subtask(Subtask(tasks[id(root)], ident="s0"))
        return hp


def export_goals(dom: Any, agent: str = "human") -> list[HddlGoal]:
    """Every goal of a loaded domain (``compiler.pipeline.load``) as HDDL texts."""
    from unified_planning.io import PDDLWriter

    task = dom.task
    if agent not in task.agents:
        from cdp_symbolic.errors import suggest

        raise CdpInputError(
            f"unknown agent {agent!r}", path="--agent", hint=suggest(agent, list(task.agents))
        )
    b = _Builder(task, dom.model.problem, agent)
    out = []
    used: set[str] = set()
    for goal in dom.goals.goals:
        hp = b.build(goal, slug(task.name))
        w = PDDLWriter(hp)
        name = slug(goal.name)
        name = next(n for n in (name, *(f"{name}_{i}" for i in range(2, 10**6))) if n not in used)
        used.add(name)  # two goal names that differ only in punctuation get _2, _3, ...
        out.append(HddlGoal(goal.name, name, w.get_domain(), w.get_problem(), hp))
    return out


def plan_steps(plan: Any, task: Any) -> list[str]:
    """A UP plan's primitive actions as our step strings (the agent argument dropped)."""
    from cdp_symbolic.grounding.task import format_step

    actions = plan.action_plan.actions if hasattr(plan, "action_plan") else plan.actions
    out = []
    for ai in actions:
        name = ai.action.name
        args = [str(p) for p in ai.actual_parameters]
        sig = task.signature(name)
        if sig is not None and sig.agent_pos is not None:
            del args[sig.agent_pos]
        out.append(format_step(name, args))
    return out


def structure(hp: Any) -> dict[str, Any]:
    """Tasks, methods (task, subtasks, ordering) and the initial network, for comparing
    a written problem with the one UP's reader reads back."""

    def net(tn: Any) -> dict[str, Any]:
        subs = sorted(
            (s.identifier, s.task.name, tuple(str(p) for p in s.parameters)) for s in tn.subtasks
        )
        to = tn.total_order()
        po = tn.partial_order()
        if len(tn.subtasks) <= 1:
            order: Any = "total"
        elif to is not None:
            order = ("total", tuple(to))
        else:
            order = ("partial", tuple(sorted(po or ())))
        return {"subtasks": subs, "order": order}

    return {
        "tasks": sorted(t.name for t in hp.tasks),
        "methods": {m.name: {"task": m.achieved_task.task.name, **net(m)} for m in hp.methods},
        "initial": net(hp.task_network),
    }
