"""What the grounder reads from a planning problem, from either of two front ends.

:class:`Lifted` holds the schemas, the true ``:init`` atoms, the goal literals, the
objects and the types. :func:`lift_up` reads it off a unified-planning ``Problem``;
:func:`lift_outline` reads the same thing straight off the checked outlines of the
two files (:mod:`cdp_symbolic.pddl.outline`), so that a command can ground without
importing unified-planning (about 0.9 s, most of it scipy.stats via ConfigSpace).

The two must agree exactly. :func:`lift_outline` follows unified-planning's reading
rules where they matter: names are lower-case; the type hierarchy follows
unified-planning's reading of ``(:types ...)`` (:class:`_Types`: a root type's parent
is ``object`` when the domain uses ``object``, with its special cases when ``object``
itself is declared); the initial state is the explicit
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
    AGENT_TYPE,
    EqTest,
    Literal,
    Schema,
    Term,
    is_agent_type,
    lift_schema,
    literals,
)
from cdp_symbolic.grounding.task import Signature
from cdp_symbolic.pddl.outline import DomainOutline, ProblemOutline, Typed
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
    """The type hierarchy as unified-planning 1.3 builds it from ``(:types ...)``.

    Its rules (``PDDLReader._parse_problem``): ``object`` is *needed* when a predicate
    argument, constant or action parameter is untyped or of type ``object``. Per group
    ``a b - t`` of the typed list, a group without a parent gets ``object`` when it is
    needed; a name ``object`` in a group makes the parent none for itself and for the
    rest of that group. A parent that is declared is the parent; an undeclared
    ``object`` that is not needed means none; any other undeclared parent becomes a
    new root. A needed ``object`` is a type even when it is never declared.
    """

    def __init__(self, domain: DomainOutline) -> None:
        needed = any(
            t.type == OBJECT
            for t in (
                *(p for s in domain.predicates for p in s.params),
                *domain.constants,
                *(p for a in domain.actions for p in a.sig.params),
            )
        )
        declared: dict[str, str | None] = {}
        for father, names in _groups(domain.types):
            if father is None and needed:
                father = OBJECT
            for name in names:
                if name == OBJECT:
                    father = None  # for the rest of the group too, as UP reads it
                declared[name] = father
        self.parent: dict[str, str | None] = {}

        def declare(kind: str, father: str | None) -> None:
            if kind in self.parent:
                return
            if father is not None and father not in self.parent:
                if father in declared and father != kind:
                    declare(father, declared[father])
                elif father == OBJECT and not needed:
                    father = None
                else:
                    self.parent[father] = None  # undeclared: a new root
            self.parent[kind] = father

        for kind, father in declared.items():
            declare(kind, father)
        if needed:
            self.parent.setdefault(OBJECT, None)

    def chain(self, kind: str) -> list[str]:
        out = [kind]
        while (up := self.parent.get(out[-1])) is not None and up not in out:
            out.append(up)
        return out

    def is_agent(self, kind: str) -> bool:
        return AGENT_TYPE in self.chain(kind)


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


def _groups(types: Iterable[Typed]) -> list[tuple[str | None, list[str]]]:
    """The groups ``a b - t`` of a typed list, in order: (parent or None, names)."""
    out: list[tuple[str | None, list[str]]] = []
    last: int | None | str = "start"
    for t in types:
        if t.type_at != last or not out:
            out.append((t.type if t.type_at is not None else None, []))
            last = t.type_at
        out[-1][1].append(t.name)
    return out


def _candidates(kind: str, objects: Iterable[tuple[str, str]], types: _Types) -> tuple[str, ...]:
    """The objects of type ``kind`` or below (``object``: those under it, as in UP)."""
    return tuple(sorted(o for o, t in objects if kind in types.chain(t)))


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
