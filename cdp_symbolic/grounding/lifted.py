"""What the grounder reads from a planning problem, from either of two front ends.

:class:`Lifted` holds the schemas, the true ``:init`` atoms, the goal literals, the
objects and the types. :func:`lift_up` reads it off a unified-planning ``Problem``;
:func:`lift_outline` reads the same thing straight off the checked outlines of the
two files (:mod:`cdp_symbolic.pddl.outline`), so that a command can ground without
importing unified-planning (about 0.9 s, most of it scipy.stats via ConfigSpace).

The two must agree exactly. :func:`lift_outline` follows unified-planning's reading
rules where they matter: names are lower-case; a root type's parent is ``object``
when the domain uses ``object`` (an untyped or ``- object`` predicate argument,
constant or action parameter) and none otherwise; the initial state is the explicit
``:init`` atoms, each once in first-seen order, a ``(not ...)`` fact saying nothing;
domain constants are objects. ``tests/test_lifted.py`` compares the ground tasks of both
front ends on every domain in the repository and on random domains.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from cdp_symbolic.errors import CdpInputError, UnsupportedError
from cdp_symbolic.grounding.schema import (
    EqTest,
    Literal,
    Schema,
    Term,
    is_agent_type,
    lift_schema,
    literals,
)
from cdp_symbolic.grounding.task import Signature
from cdp_symbolic.pddl.outline import DomainOutline, ProblemOutline
from cdp_symbolic.pddl.sexpr import Atom, SList

OBJECT = "object"
Fact = tuple[str, tuple[str, ...]]


@dataclass(frozen=True, slots=True)
class Lifted:
    """A problem as the grounder needs it (see the module docstring)."""

    name: str
    schemas: tuple[Schema, ...]
    signatures: tuple[Signature, ...]
    fluents: frozenset[str]
    init: tuple[Fact, ...]  # the true explicit :init atoms, in file order
    goal_lits: tuple[Literal, ...]
    goal_eqs: tuple[EqTest, ...]
    objects: tuple[tuple[str, str], ...]  # (name, type), sorted
    agents: tuple[str, ...]  # sorted
    type_parents: tuple[tuple[str, str | None], ...]  # sorted


# -- from unified-planning ------------------------------------------------------------


def lift_up(problem: Any) -> Lifted:
    """:class:`Lifted` from a unified-planning ``Problem``."""
    for fluent, default in problem.fluents_defaults.items():
        if default.is_bool_constant() and default.bool_constant_value():
            raise UnsupportedError(
                f"fluent {fluent.name} defaults to true; only the closed"
                " world (unlisted atoms are false) is supported"
            )
    init = tuple(
        (fl.fluent().name, tuple(a.object().name for a in fl.args))
        for fl, value in problem.explicit_initial_values.items()
        if value.is_bool_constant() and value.bool_constant_value()
    )
    schemas = tuple(lift_schema(problem, a) for a in problem.actions)
    goal_lits: list[Literal] = []
    goal_eqs: list[EqTest] = []
    for g in problem.goals:
        literals(g, {}, "goal", goal_lits, goal_eqs)
    return Lifted(
        name=problem.name,
        schemas=schemas,
        signatures=tuple(
            Signature(
                a.name,
                tuple(p.name for p in a.parameters),
                tuple(p.type.name for p in a.parameters),
                s.agent_pos,
            )
            for a, s in zip(problem.actions, schemas, strict=True)
        ),
        fluents=frozenset(f.name for f in problem.fluents),
        init=init,
        goal_lits=tuple(goal_lits),
        goal_eqs=tuple(goal_eqs),
        objects=tuple(sorted((o.name, o.type.name) for o in problem.all_objects)),
        agents=tuple(sorted(o.name for o in problem.all_objects if is_agent_type(o.type))),
        type_parents=tuple(
            sorted(
                (t.name, t.father.name if t.father is not None else None)
                for t in problem.user_types
            )
        ),
    )


def _father(t: Any) -> str | None:
    return t.father.name if t.father is not None else None


# -- from the outlines ----------------------------------------------------------------


class _Types:
    """The type hierarchy as unified-planning builds it from ``(:types ...)``."""

    def __init__(self, domain: DomainOutline) -> None:
        uses_object = any(
            t.type == OBJECT
            for t in (
                *(p for s in domain.predicates for p in s.params),
                *domain.constants,
                *(p for a in domain.actions for p in a.sig.params),
            )
        )
        self.parent: dict[str, str | None] = {}
        for t in domain.types:
            if t.name == OBJECT:
                self.parent[t.name] = None
            elif t.type == OBJECT:
                self.parent[t.name] = OBJECT if uses_object else None
            else:
                self.parent[t.name] = t.type
        for father in [p for p in self.parent.values() if p is not None]:
            self.parent.setdefault(father, None)  # an undeclared parent: a new root
        if uses_object:
            self.parent.setdefault(OBJECT, None)

    def chain(self, kind: str) -> list[str]:
        out = [kind]
        while (up := self.parent.get(out[-1])) is not None and up not in out:
            out.append(up)
        return out

    def is_agent(self, kind: str) -> bool:
        return "agent" in self.chain(kind)


def _term(node: Atom | SList, params: dict[str, int], where: str) -> Term:
    if isinstance(node, Atom):
        if node.text.startswith("?"):
            return ("p", params[node.text[1:]])
        return ("o", node.text)
    raise UnsupportedError(f"unsupported term in {where}")


def _literals(
    node: Atom | SList | None,
    params: dict[str, int],
    where: str,
    lits: list[Literal],
    eqs: list[EqTest],
    positive: bool = True,
) -> None:
    """Flatten a checked condition: (and ...), (not ...), (= a b) and atoms."""
    if not isinstance(node, SList) or not node.items:
        return
    head = node.head
    args = node.items[1:]
    if head == "and" and positive:
        for child in args:
            _literals(child, params, where, lits, eqs, positive)
    elif head == "not":
        _literals(args[0], params, where, lits, eqs, not positive)
    elif head == "=":
        eqs.append((positive, _term(args[0], params, where), _term(args[1], params, where)))
    elif head is not None:
        lits.append((positive, head, tuple(_term(a, params, where) for a in args)))
    else:
        raise UnsupportedError(f"unsupported precondition in {where}")


def _effects(
    node: Atom | SList | None, params: dict[str, int], where: str
) -> tuple[list[Literal], list[Literal]]:
    add: list[Literal] = []
    delete: list[Literal] = []

    def rec(n: Atom | SList, positive: bool) -> None:
        if not isinstance(n, SList) or not n.items or n.head == "increase":
            return  # "()", or a unit action cost (the fragment allows only 1)
        if n.head == "and":
            for child in n.items[1:]:
                rec(child, positive)
        elif n.head == "not":
            rec(n.items[1], not positive)
        else:
            lit = (True, n.head or "", tuple(_term(a, params, where) for a in n.items[1:]))
            (add if positive else delete).append(lit)

    if node is not None:
        rec(node, True)
    return add, delete


def _candidates(kind: str, objects: Iterable[tuple[str, str]], types: _Types) -> tuple[str, ...]:
    return tuple(sorted(o for o, t in objects if kind == OBJECT or kind in types.chain(t)))


def lift_outline(domain: DomainOutline, problem: ProblemOutline) -> Lifted:
    """:class:`Lifted` from the outlines of a checked domain and problem file."""
    types = _Types(domain)
    declared: dict[str, str] = {}
    for o in (*domain.constants, *problem.objects):
        declared.setdefault(o.name, o.type)
    objects = tuple(sorted(declared.items()))
    schemas: list[Schema] = []
    signatures: list[Signature] = []
    for action in domain.actions:
        sig = action.sig
        where = f"action {sig.name}"
        params = {p.name[1:]: i for i, p in enumerate(sig.params)}
        agent_pos = [i for i, p in enumerate(sig.params) if types.is_agent(p.type)]
        if len(agent_pos) > 1:
            names = ", ".join(sig.params[i].name[1:] for i in agent_pos)
            raise CdpInputError(
                f"action {sig.name} has {len(agent_pos)} agent parameters "
                f"({names}); expected at most one"
            )
        pre: list[Literal] = []
        eqs: list[EqTest] = []
        _literals(action.precondition, params, where, pre, eqs)
        add, delete = _effects(action.effect, params, where)
        schemas.append(
            Schema(
                sig.name,
                tuple((p.name[1:], _candidates(p.type, objects, types)) for p in sig.params),
                agent_pos[0] if agent_pos else None,
                tuple(pre),
                tuple(eqs),
                tuple(add),
                tuple(delete),
            )
        )
        signatures.append(
            Signature(
                sig.name,
                tuple(p.name[1:] for p in sig.params),
                tuple(p.type for p in sig.params),
                agent_pos[0] if agent_pos else None,
            )
        )
    goal_lits: list[Literal] = []
    goal_eqs: list[EqTest] = []
    _literals(problem.goal, {}, "goal", goal_lits, goal_eqs)
    return Lifted(
        name=problem.name,
        schemas=tuple(schemas),
        signatures=tuple(signatures),
        fluents=frozenset(p.name for p in domain.predicates),
        init=_init(problem),
        goal_lits=tuple(goal_lits),
        goal_eqs=tuple(goal_eqs),
        objects=objects,
        agents=tuple(sorted(o for o, t in objects if types.is_agent(t))),
        type_parents=tuple(sorted(types.parent.items(), key=lambda kv: kv[0])),
    )


def _init(problem: ProblemOutline) -> tuple[Fact, ...]:
    """The atoms ``:init`` lists, each once, in first-seen order (closed world: a
    ``(not ...)`` fact says nothing, as unified-planning reads it)."""
    seen: dict[Fact, None] = {}
    for fact in problem.init:
        if isinstance(fact, SList) and fact.head not in ("=", "not"):  # "=": total-cost
            seen.setdefault((fact.head or "", tuple(a.text for a in fact.items[1:])), None)  # type: ignore[union-attr]
    return tuple(seen)
