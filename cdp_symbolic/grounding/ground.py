"""Ground a unified-planning problem into a :class:`GroundTask`.

Our own grounder: each action schema is instantiated by backtracking over typed
objects, pruning with static atoms and equality as soon as their arguments are
bound, then a relaxed-reachability fixpoint keeps only actions whose positive
preconditions can become true. Agents are the parameters of type ``agent``.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from cdp_symbolic.errors import CdpInputError, UnsupportedError
from cdp_symbolic.grounding.task import GroundAction, GroundTask, Signature, format_step

AGENT_TYPE = "agent"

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


def _bindings(schema: _Schema, static_true: set[str],
              static_preds: set[str]) -> Iterator[list[str]]:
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

    def rec(k: int) -> Iterator[list[str]]:
        if not ok(k, binding):
            return
        if k == n:
            yield list(binding)
            return
        for obj in schema.params[k][1]:
            binding[k] = obj
            yield from rec(k + 1)

    yield from rec(0)


def ground_problem(problem: Any) -> GroundTask:
    """Ground a unified-planning ``Problem`` (STRIPS + typing + negation + equality)."""
    init_true: set[str] = set()
    for fl_exp, value in problem.initial_values.items():
        if value.is_bool_constant() and value.bool_constant_value():
            init_true.add(format_step(fl_exp.fluent().name,
                                      (a.object().name for a in fl_exp.args)))
    schemas = [_schema(problem, a) for a in problem.actions]
    changed = {lit[1] for s in schemas for lit in (*s.add, *s.delete)}
    static_preds = {f.name for f in problem.fluents} - changed
    static_true = {a for a in init_true if a[1:].split(" ", 1)[0].rstrip(")") in static_preds}

    # instantiate, then relaxed reachability over positive dynamic preconditions
    candidates: list[tuple[_Schema, list[str], list[str], list[str], list[str]]] = []
    for s in schemas:
        for b in _bindings(s, static_true, static_preds):
            pos = [_atom(p, a, b) for v, p, a in s.pre if v and p not in static_preds]
            neg = [_atom(p, a, b) for v, p, a in s.pre if not v and p not in static_preds]
            candidates.append((s, b, pos, neg, [_atom(p, a, b) for _, p, a in s.add]))
    reached = set(init_true)
    alive = [False] * len(candidates)
    grew = True
    while grew:
        grew = False
        for i, (_, _, pos, _, add) in enumerate(candidates):
            if not alive[i] and all(p in reached for p in pos):
                alive[i] = True
                grew = True
                reached.update(add)

    goal_lits: list[Literal] = []
    goal_eqs: list[EqTest] = []
    for g in problem.goals:
        _literals(g, {}, "goal", goal_lits, goal_eqs)
    goal_atoms = [_atom(p, a, []) for _, p, a in goal_lits]
    atoms = tuple(sorted(reached | set(goal_atoms)))
    index = {a: i for i, a in enumerate(atoms)}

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


def ground(model: Any) -> GroundTask:
    """Ground a :class:`~cdp_symbolic.pddl.reader.PddlModel` (or a UP problem)."""
    problem = getattr(model, "problem", model)
    path = getattr(model, "domain_path", None)
    try:
        return ground_problem(problem)
    except CdpInputError as err:
        if err.path is None and path is not None:
            raise type(err)(err.message, path=path, hint=err.hint, trail=err.trail) from err
        raise
