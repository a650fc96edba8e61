"""Ground a unified-planning problem into a :class:`GroundTask`.

Our own grounder: each action schema is instantiated by backtracking over typed
objects, each parameter drawn only from values that its static preconditions allow
given the parameters already bound, pruning with static atoms and equality as soon as
their arguments are bound; then a relaxed-reachability fixpoint keeps only actions
whose positive preconditions can become true. Agents are the parameters of type
``agent``.

Bounded: the initial state is read from the explicit ``:init`` atoms only (closed
world: an atom not listed is false), never from the objects^arity atoms UP's
``initial_values`` would build; and before instantiating, an upper bound on the
ground actions (:func:`estimate_ground_actions`) is checked against
``max_ground_actions`` (default :data:`DEFAULT_MAX_GROUND_ACTIONS`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from cdp_symbolic.errors import CdpInputError, UnsupportedError
from cdp_symbolic.grounding.task import GroundAction, GroundTask, Signature, format_step
from cdp_symbolic.pddl.progress import heartbeat, size_text

AGENT_TYPE = "agent"
# Refuse to ground past this many (estimated) ground actions. A ground action costs
# about 1-2 kB while grounding (more with many atoms: its masks have one bit an atom),
# so the default stays well inside a 2 GB address space and a few seconds a
# 100,000 actions; raise it with ``max_ground_actions=`` or ``--max-ground-actions``.
DEFAULT_MAX_GROUND_ACTIONS = 1_000_000
# The bitmasks of the ground actions, summed, may take at most this many bytes (a mask
# is as wide as its highest atom index): the memory bound the action count cannot give.
MAX_MASK_BYTES = 600_000_000

# A literal template: (positive?, predicate, args) where an arg is ("p", i) for the
# i-th parameter or ("o", name) for an object/constant.
Term = tuple[str, Any]
Literal = tuple[bool, str, tuple[Term, ...]]
EqTest = tuple[bool, Term, Term]


@dataclass(frozen=True, slots=True)
class _Schema:
    name: str
    params: tuple[tuple[str, tuple[str, ...]], ...]  # (param name, candidate objects)
    agent_pos: int | None
    pre: tuple[Literal, ...]
    eqs: tuple[EqTest, ...]
    add: tuple[Literal, ...]
    delete: tuple[Literal, ...]


def _is_agent_type(t: Any) -> bool:
    while t is not None:
        if getattr(t, "name", None) == AGENT_TYPE:
            return True
        t = getattr(t, "father", None)
    return False


def _term(node: Any, params: dict[str, int], where: str) -> Term:
    if node.is_parameter_exp():
        return ("p", params[node.parameter().name])
    if node.is_object_exp():
        return ("o", node.object().name)
    raise UnsupportedError(f"unsupported term {node} in {where}")


def _literals(node: Any, params: dict[str, int], where: str,
              lits: list[Literal], eqs: list[EqTest], positive: bool = True) -> None:
    """Flatten a conjunction of (negated) atoms and equalities."""
    if node.is_and() and positive:
        for arg in node.args:
            _literals(arg, params, where, lits, eqs, positive)
    elif node.is_not():
        _literals(node.arg(0), params, where, lits, eqs, not positive)
    elif node.is_fluent_exp():
        fl = node.fluent()
        if not fl.type.is_bool_type():
            raise UnsupportedError(f"numeric fluent {fl.name} in {where}")
        lits.append((positive, fl.name, tuple(_term(a, params, where) for a in node.args)))
    elif node.is_equals():
        eqs.append((positive, _term(node.arg(0), params, where), _term(node.arg(1), params, where)))
    elif node.is_bool_constant():
        if node.bool_constant_value() != positive:
            lits.append((True, "__false__", ()))
    else:
        raise UnsupportedError(f"unsupported precondition {node} in {where}")


def _schema(problem: Any, action: Any) -> _Schema:
    params = {p.name: i for i, p in enumerate(action.parameters)}
    where = f"action {action.name}"
    agent_pos = [i for i, p in enumerate(action.parameters) if _is_agent_type(p.type)]
    if len(agent_pos) > 1:
        names = ", ".join(action.parameters[i].name for i in agent_pos)
        raise CdpInputError(f"action {action.name} has {len(agent_pos)} agent parameters "
                            f"({names}); expected at most one")
    pre: list[Literal] = []
    eqs: list[EqTest] = []
    for cond in action.preconditions:
        _literals(cond, params, where, pre, eqs)
    add: list[Literal] = []
    delete: list[Literal] = []
    for eff in action.effects:
        if eff.is_conditional() or eff.is_forall():
            raise UnsupportedError(f"conditional or forall effect in {where}")
        if not eff.value.is_bool_constant():
            raise UnsupportedError(f"non-boolean effect in {where}")
        lit = (True, eff.fluent.fluent().name,
               tuple(_term(a, params, where) for a in eff.fluent.args))
        (add if eff.value.bool_constant_value() else delete).append(lit)
    cands = tuple(
        (p.name, tuple(sorted(o.name for o in problem.objects(p.type))))
        for p in action.parameters
    )
    return _Schema(action.name, cands, agent_pos[0] if agent_pos else None,
                   tuple(pre), tuple(eqs), tuple(add), tuple(delete))


def _resolve(term: Term, binding: list[str]) -> str:
    return binding[term[1]] if term[0] == "p" else term[1]


def _atom(pred: str, args: tuple[Term, ...], binding: list[str]) -> str:
    return format_step(pred, (_resolve(t, binding) for t in args))


# For parameter k: (positions of the parameters bound before k, table from their
# values to the values of parameter k that some static atom allows).
_Filter = tuple[tuple[int, ...], dict[tuple[str, ...], set[str]]]


def _matching(lit: Literal, facts: list[tuple[str, ...]]) -> Iterator[dict[int, str]]:
    """Parameter values of the static atoms that fit ``lit``'s constants and repeats."""
    for args in facts:
        if len(args) != len(lit[2]):
            continue
        values: dict[int, str] = {}
        for (kind, ref), arg in zip(lit[2], args, strict=True):
            if kind == "o" and ref != arg or kind == "p" and values.setdefault(ref, arg) != arg:
                break
        else:
            yield values


def _filters(schema: _Schema, static_facts: dict[str, list[tuple[str, ...]]],
             static_preds: set[str]) -> list[list[_Filter]]:
    """Semi-join tables: which values each positive static precondition leaves a parameter."""
    out: list[list[_Filter]] = [[] for _ in schema.params]
    for lit in schema.pre:
        if not lit[0] or lit[1] not in static_preds:
            continue
        params = sorted({t[1] for t in lit[2] if t[0] == "p"})
        for k in params:
            earlier = tuple(j for j in params if j < k)
            table: dict[tuple[str, ...], set[str]] = {}
            for values in _matching(lit, static_facts.get(lit[1], [])):
                table.setdefault(tuple(values[j] for j in earlier), set()).add(values[k])
            out[k].append((earlier, table))
    return out


def estimate_ground_actions(schema: _Schema, static_facts: dict[str, list[tuple[str, ...]]],
                            static_preds: set[str]) -> int:
    """An upper bound on the schema's ground actions, without instantiating them.

    Each parameter keeps the typed objects its one-parameter static preconditions
    allow; then disjoint groups of parameters that share a static precondition count
    as that precondition's matching atoms (the smallest groups first), the rest as
    the product of their candidates.
    """
    cands = [set(objs) for _, objs in schema.params]
    if any(lit[1] == "__false__" for lit in schema.pre):
        return 0
    groups: list[tuple[int, tuple[int, ...]]] = []
    static = [lit for lit in schema.pre if lit[0] and lit[1] in static_preds]
    for lit in sorted(static, key=lambda lit: len({t[1] for t in lit[2] if t[0] == "p"})):
        params = tuple(sorted({t[1] for t in lit[2] if t[0] == "p"}))
        rows = {tuple(v[j] for j in params)
                for v in _matching(lit, static_facts.get(lit[1], []))
                if all(v[j] in cands[j] for j in params)}
        if len(params) == 1:
            cands[params[0]] &= {r[0] for r in rows}
        elif params:
            groups.append((len(rows), params))
        elif not rows:
            return 0  # a ground static precondition that is false
    covered: set[int] = set()
    total = 1
    for size, params in sorted(groups, key=lambda g: g[0] / math.prod(len(cands[j]) or 1
                                                                      for j in g[1])):
        if covered.isdisjoint(params):
            total *= min(size, math.prod(len(cands[j]) for j in params))
            covered.update(params)
    return total * math.prod(len(c) for j, c in enumerate(cands) if j not in covered)


def _bindings(schema: _Schema, static_true: set[str], static_preds: set[str],
              filters: list[list[_Filter]]) -> Iterator[list[str]]:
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
                if (_atom(pred, args, binding) in static_true) != positive:
                    return False
            else:
                positive, a, b = item
                if (_resolve(a, binding) == _resolve(b, binding)) != positive:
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


def _init_atoms(problem: Any) -> set[str]:
    """The true atoms of the initial state: the explicit ``:init`` atoms (closed world).

    UP's ``initial_values`` would also list every other atom, false by default, for
    objects^arity of them; a fluent whose default is true would need exactly that.
    """
    for fluent, default in problem.fluents_defaults.items():
        if default.is_bool_constant() and default.bool_constant_value():
            raise UnsupportedError(f"fluent {fluent.name} defaults to true; only the closed"
                                   " world (unlisted atoms are false) is supported")
    true: set[str] = set()
    for fl_exp, value in problem.explicit_initial_values.items():
        if value.is_bool_constant() and value.bool_constant_value():
            true.add(format_step(fl_exp.fluent().name, (a.object().name for a in fl_exp.args)))
    return true


def _check_size(estimates: dict[str, int], limit: int) -> None:
    total = sum(estimates.values())
    if total <= limit:
        return
    name, worst = max(estimates.items(), key=lambda kv: (kv[1], kv[0]))
    raise CdpInputError(
        f"grounding would create up to {total:,} ground actions ({worst:,} of them from"
        f" action {name}), over the limit of {limit:,}",
        hint=f"raise it with --max-ground-actions {_round_up(total)}, or add static"
        f" preconditions (or types) that narrow action {name}'s parameters",
    )


def _check_mask_bytes(candidates: list[Any], alive: list[bool], index: dict[str, int],
                      static_preds: set[str]) -> None:
    """Refuse before building a task whose bitmasks alone would exceed MAX_MASK_BYTES.

    A mask is a Python int as wide as its highest atom index, so many actions over
    many atoms cost actions x atoms / 8 bytes even though each names only a few atoms.
    """
    total = 0
    for i, (s, b, pos, neg, add) in enumerate(candidates):
        if alive[i]:
            dele = [_atom(p, a, b) for _, p, a in s.delete]
            for names in (pos, neg, add, dele):
                top = max((index.get(nm, -1) for nm in names), default=-1)
                total += 28 + 4 * (top // 30 + 1)  # CPython: 30-bit digits, 4 bytes each
    if total > MAX_MASK_BYTES:
        n_alive = sum(alive)
        raise CdpInputError(
            f"the ground task would need {size_text(total)} of bitmasks ({n_alive:,} ground"
            f" actions over {len(index):,} atoms), over the {size_text(MAX_MASK_BYTES)} limit",
            hint="use fewer objects, or static preconditions that rule out more actions",
        )


def _round_up(n: int) -> int:
    """A round number not below n (1,234,567 -> 2,000,000)."""
    scale = 10 ** (len(str(n)) - 1)
    return -(-n // scale) * scale


def ground_problem(problem: Any,
                   max_ground_actions: int = DEFAULT_MAX_GROUND_ACTIONS) -> GroundTask:
    """Ground a unified-planning ``Problem`` (STRIPS + typing + negation + equality).

    Raises CdpInputError, before instantiating anything, when the estimated number of
    ground actions exceeds ``max_ground_actions``.
    """
    init_true = _init_atoms(problem)
    schemas = [_schema(problem, a) for a in problem.actions]
    changed = {lit[1] for s in schemas for lit in (*s.add, *s.delete)}
    static_preds = {f.name for f in problem.fluents} - changed
    static_facts: dict[str, list[tuple[str, ...]]] = {}
    for fl_exp in problem.explicit_initial_values:
        name = fl_exp.fluent().name
        if name in static_preds and format_step(
                name, (a.object().name for a in fl_exp.args)) in init_true:
            static_facts.setdefault(name, []).append(tuple(a.object().name for a in fl_exp.args))
    static_true = {a for a in init_true if a[1:].split(" ", 1)[0].rstrip(")") in static_preds}
    estimates = {s.name: estimate_ground_actions(s, static_facts, static_preds) for s in schemas}
    _check_size(estimates, max_ground_actions)

    with heartbeat(f"grounding {problem.name}: at most {sum(estimates.values()):,} actions"):
        return _instantiate(problem, schemas, init_true, static_true, static_preds,
                            static_facts)


def _instantiate(problem: Any, schemas: list[_Schema], init_true: set[str],
                 static_true: set[str], static_preds: set[str],
                 static_facts: dict[str, list[tuple[str, ...]]]) -> GroundTask:
    # instantiate, then relaxed reachability over positive dynamic preconditions
    candidates: list[tuple[_Schema, list[str], list[str], list[str], list[str]]] = []
    for s in schemas:
        filters = _filters(s, static_facts, static_preds)
        for b in _bindings(s, static_true, static_preds, filters):
            pos = [_atom(p, a, b) for v, p, a in s.pre if v and p not in static_preds]
            neg = [_atom(p, a, b) for v, p, a in s.pre if not v and p not in static_preds]
            candidates.append((s, b, pos, neg, [_atom(p, a, b) for _, p, a in s.add]))
    reached, alive = _relaxed_fixpoint(init_true, [(c[2], c[4]) for c in candidates])

    goal_lits: list[Literal] = []
    goal_eqs: list[EqTest] = []
    for g in problem.goals:
        _literals(g, {}, "goal", goal_lits, goal_eqs)
    goal_atoms = [_atom(p, a, []) for _, p, a in goal_lits]
    atoms = tuple(sorted(reached | set(goal_atoms)))
    index = {a: i for i, a in enumerate(atoms)}
    _check_mask_bytes(candidates, alive, index, static_preds)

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
        dele = [_atom(p, a, b) for _, p, a in s.delete]
        actions.append(GroundAction(
            name=format_step(s.name, b), schema=s.name, args=tuple(b), agent=agent,
            step=format_step(s.name, step_args), pre_pos=mask(pos), pre_neg=mask(neg),
            add=mask(add), delete=mask(dele),
        ))
    actions.sort(key=lambda a: a.name)
    static_mask = mask(sorted(static_true))
    goal_pos = mask([a for (v, _, _), a in zip(goal_lits, goal_atoms, strict=True) if v])
    goal_neg = mask([a for (v, _, _), a in zip(goal_lits, goal_atoms, strict=True) if not v])
    eq_false = any((_resolve(a, []) == _resolve(b, [])) != positive for positive, a, b in goal_eqs)
    if eq_false or any(lit[1] == "__false__" for lit in goal_lits):
        goal_pos |= 1 << len(atoms)  # unsatisfiable: a bit that no state has
    objects = tuple(sorted((o.name, o.type.name) for o in problem.all_objects))
    agents = tuple(sorted(ob.name for ob in problem.all_objects if _is_agent_type(ob.type)))
    signatures = tuple(
        Signature(a.name, tuple(p.name for p in a.parameters),
                  tuple(p.type.name for p in a.parameters), s.agent_pos)
        for a, s in zip(problem.actions, schemas, strict=True)
    )
    type_parents = tuple(sorted(
        (t.name, t.father.name if t.father is not None else None)
        for t in problem.user_types
    ))
    return GroundTask.build(
        signatures=signatures, type_parents=type_parents,
        name=problem.name, atoms=atoms, actions=tuple(actions), init=mask(sorted(init_true)),
        goal_pos=goal_pos, goal_neg=goal_neg, objects=objects, agents=agents,
        static_mask=static_mask,
    )


def _relaxed_fixpoint(init: set[str], candidates: list[tuple[list[str], list[str]]]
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
    problem = getattr(model, "problem", model)
    path = getattr(model, "domain_path", None)
    try:
        return ground_problem(problem, max_ground_actions)
    except CdpInputError as err:
        if err.path is None and path is not None:
            raise type(err)(err.message, path=path, hint=err.hint, trail=err.trail) from err
        raise
