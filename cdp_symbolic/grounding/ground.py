"""Ground a problem into a :class:`GroundTask`.

The problem comes as a :class:`~cdp_symbolic.grounding.lifted.Lifted` (schemas,
``:init`` atoms, goal, objects, types), read from the checked outlines of the files
or from a unified-planning ``Problem``; ``tests/test_lifted.py`` shows both readings
give the same task. Our own grounder: each action schema is instantiated by backtracking over typed
objects, each parameter drawn only from values that its static preconditions allow
given the parameters already bound, pruning with static atoms and equality as soon as
their arguments are bound; then a relaxed-reachability fixpoint keeps only actions
whose positive preconditions can become true. Agents are the parameters of type
``agent``.

Bounded: the initial state is read from the explicit ``:init`` atoms only (closed
world: an atom not listed is false), never from the objects^arity atoms UP's
``initial_values`` would build; and before instantiating, an upper bound on the
ground actions (:mod:`~cdp_symbolic.grounding.estimate`) is checked against
``max_ground_actions`` (default :data:`DEFAULT_MAX_GROUND_ACTIONS`). The schemas
being instantiated come from :mod:`~cdp_symbolic.grounding.schema`.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace
from typing import Any

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.grounding.estimate import (
    DEFAULT_MAX_GROUND_ACTIONS,
    check_mask_bytes,
    check_size,
    estimate_ground_actions,
    matching,
)
from cdp_symbolic.grounding.lifted import Lifted, lift_up
from cdp_symbolic.grounding.schema import (
    Schema,
    ground_atom,
    resolve,
)
from cdp_symbolic.grounding.task import GroundAction, GroundTask, format_step
from cdp_symbolic.pddl.progress import heartbeat

# For parameter k: (positions of the parameters bound before k, table from their
# values to the values of parameter k that some static atom allows).
_Filter = tuple[tuple[int, ...], dict[tuple[str, ...], set[str]]]


def _filters(
    schema: Schema, static_facts: dict[str, list[tuple[str, ...]]], static_preds: set[str]
) -> list[list[_Filter]]:
    """Semi-join tables: which values each positive static precondition leaves a parameter."""
    out: list[list[_Filter]] = [[] for _ in schema.params]
    for lit in schema.pre:
        if not lit[0] or lit[1] not in static_preds:
            continue
        params = sorted({t[1] for t in lit[2] if t[0] == "p"})
        for k in params:
            earlier = tuple(j for j in params if j < k)
            table: dict[tuple[str, ...], set[str]] = {}
            for values in matching(lit, static_facts.get(lit[1], [])):
                table.setdefault(tuple(values[j] for j in earlier), set()).add(values[k])
            out[k].append((earlier, table))
    return out


def _bindings(
    schema: Schema, static_true: set[str], static_preds: set[str], filters: list[list[_Filter]]
) -> Iterator[list[str]]:
    """Parameter bindings consistent with static preconditions and equality tests."""
    n = len(schema.params)

    # checks that become decidable once parameter k-1 is bound
    checks: list[list[tuple[str, Any]]] = [[] for _ in range(n + 1)]
    for lit in schema.pre:
        if lit[1] in static_preds or lit[1] == "__false__":
            k = max((t[1] + 1 for t in lit[2] if t[0] == "p"), default=0)
            checks[k].append(("lit", lit))
    for eq in schema.eqs:
        k = max((t[1] + 1 for t in (eq[1], eq[2]) if t[0] == "p"), default=0)
        checks[k].append(("eq", eq))

    def ok(k: int, binding: list[str]) -> bool:
        for kind, item in checks[k]:
            if kind == "lit":
                positive, pred, args = item
                if pred == "__false__":
                    return False
                if (ground_atom(pred, args, binding) in static_true) != positive:
                    return False
            else:
                positive, a, b = item
                if (resolve(a, binding) == resolve(b, binding)) != positive:
                    return False
        return True

    binding: list[str] = [""] * n
    typed = [set(objs) for _, objs in schema.params]

    def values(k: int) -> Iterator[str] | list[str]:
        """Parameter k's candidates; the static filters only skip values ``ok`` refuses."""
        if not filters[k]:
            return schema.params[k][1]
        allowed = set(typed[k])
        for earlier, table in filters[k]:
            allowed &= table.get(tuple(binding[j] for j in earlier), set())
        return sorted(allowed)

    def rec(k: int) -> Iterator[list[str]]:
        if not ok(k, binding):
            return
        if k == n:
            yield list(binding)
            return
        for obj in values(k):
            binding[k] = obj
            yield from rec(k + 1)

    yield from rec(0)


def ground_problem(
    problem: Any, max_ground_actions: int = DEFAULT_MAX_GROUND_ACTIONS
) -> GroundTask:
    """Ground a unified-planning ``Problem`` (STRIPS + typing + negation + equality)."""
    return ground_lifted(lift_up(problem), max_ground_actions)


def ground_lifted(
    lifted: Lifted, max_ground_actions: int = DEFAULT_MAX_GROUND_ACTIONS
) -> GroundTask:
    """Ground a :class:`~cdp_symbolic.grounding.lifted.Lifted` problem.

    Raises CdpInputError, before instantiating anything, when the estimated number of
    ground actions exceeds ``max_ground_actions``.
    """
    init_true = {format_step(p, args) for p, args in lifted.init}
    schemas = list(lifted.schemas)
    changed = {lit[1] for s in schemas for lit in (*s.add, *s.delete)}
    static_preds = set(lifted.fluents) - changed
    static_facts: dict[str, list[tuple[str, ...]]] = {}
    for name, args in lifted.init:
        if name in static_preds:
            static_facts.setdefault(name, []).append(args)
    static_true = {a for a in init_true if a[1:].split(" ", 1)[0].rstrip(")") in static_preds}
    estimates = {s.name: estimate_ground_actions(s, static_facts, static_preds) for s in schemas}
    check_size(estimates, max_ground_actions)

    with heartbeat(f"grounding {lifted.name}: at most {sum(estimates.values()):,} actions"):
        return _instantiate(lifted, schemas, init_true, static_true, static_preds, static_facts)


def _instantiate(
    lifted: Lifted,
    schemas: list[Schema],
    init_true: set[str],
    static_true: set[str],
    static_preds: set[str],
    static_facts: dict[str, list[tuple[str, ...]]],
) -> GroundTask:
    # instantiate, then relaxed reachability over positive dynamic preconditions
    candidates: list[tuple[Schema, list[str], list[str], list[str], list[str]]] = []
    for s in schemas:
        filters = _filters(s, static_facts, static_preds)
        for b in _bindings(s, static_true, static_preds, filters):
            pos = [ground_atom(p, a, b) for v, p, a in s.pre if v and p not in static_preds]
            neg = [ground_atom(p, a, b) for v, p, a in s.pre if not v and p not in static_preds]
            candidates.append((s, b, pos, neg, [ground_atom(p, a, b) for _, p, a in s.add]))
    reached, alive = _relaxed_fixpoint(init_true, [(c[2], c[4]) for c in candidates])

    goal_lits, goal_eqs = lifted.goal_lits, lifted.goal_eqs
    goal_atoms = [ground_atom(p, a, []) for _, p, a in goal_lits]
    atoms = tuple(sorted(reached | set(goal_atoms)))
    index = {a: i for i, a in enumerate(atoms)}
    check_mask_bytes(candidates, alive, index, static_preds)

    def mask(names: list[str]) -> int:
        m = 0
        for nm in names:
            if nm in index:
                m |= 1 << index[nm]
        return m

    actions: list[GroundAction] = []
    for i, (s, b, pos, neg, add) in enumerate(candidates):
        if not alive[i]:
            continue
        agent = b[s.agent_pos] if s.agent_pos is not None else None
        step_args = [x for k, x in enumerate(b) if k != s.agent_pos]
        dele = [ground_atom(p, a, b) for _, p, a in s.delete]
        actions.append(
            GroundAction(
                name=format_step(s.name, b),
                schema=s.name,
                args=tuple(b),
                agent=agent,
                step=format_step(s.name, step_args),
                pre_pos=mask(pos),
                pre_neg=mask(neg),
                add=mask(add),
                delete=mask(dele),
            )
        )
    actions.sort(key=lambda a: a.name)
    static_mask = mask(sorted(static_true))
    goal_pos = mask([a for (v, _, _), a in zip(goal_lits, goal_atoms, strict=True) if v])
    goal_neg = mask([a for (v, _, _), a in zip(goal_lits, goal_atoms, strict=True) if not v])
    eq_false = any((resolve(a, []) == resolve(b, [])) != positive for positive, a, b in goal_eqs)
    if eq_false or any(lit[1] == "__false__" for lit in goal_lits):
        goal_pos |= 1 << len(atoms)  # unsatisfiable: a bit that no state has
    return GroundTask.build(
        signatures=lifted.signatures,
        type_parents=lifted.type_parents,
        name=lifted.name,
        atoms=atoms,
        actions=tuple(actions),
        init=mask(sorted(init_true)),
        goal_pos=goal_pos,
        goal_neg=goal_neg,
        objects=lifted.objects,
        agents=lifted.agents,
        static_mask=static_mask,
    )


def _relaxed_fixpoint(
    init: set[str], candidates: list[tuple[list[str], list[str]]]
) -> tuple[set[str], list[bool]]:
    """Least fixpoint of "an action whose positive preconditions are all reached is alive
    and reaches its adds": each action waits on a count of missing atoms (linear time)."""
    reached = set(init)
    alive = [False] * len(candidates)
    missing = [0] * len(candidates)
    waiting: dict[str, list[int]] = {}
    ready: list[int] = []
    for i, (pos, _) in enumerate(candidates):
        need = {p for p in pos if p not in reached}
        missing[i] = len(need)
        for p in need:
            waiting.setdefault(p, []).append(i)
        if not need:
            ready.append(i)
    while ready:
        i = ready.pop()
        alive[i] = True
        for atom in candidates[i][1]:
            if atom in reached:
                continue
            reached.add(atom)
            for j in waiting.pop(atom, ()):
                missing[j] -= 1
                if missing[j] == 0:
                    ready.append(j)
    return reached, alive


def ground(model: Any, max_ground_actions: int = DEFAULT_MAX_GROUND_ACTIONS) -> GroundTask:
    """Ground a :class:`~cdp_symbolic.pddl.reader.PddlModel` (or a UP problem); errors
    without a file name the model's domain file."""
    path = getattr(model, "domain_path", None)
    try:
        if hasattr(model, "lifted"):  # a PddlModel: from its outlines, no UP needed
            return ground_lifted(model.lifted(), max_ground_actions)
        return ground_problem(model, max_ground_actions)
    except CdpInputError as err:
        if err.path is None and err.param is None and path is not None:
            raise replace(err, path=path) from err
        raise
