"""The sections of a domain and a problem, lifted out of the s-expression tree.

An outline keeps every name with its offset, so the fragment and semantic checks
can point at the exact token. It is not a planning model: that is unified-planning's
job once the checks pass.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from cdp_symbolic.errors import UnsupportedError, suggest
from cdp_symbolic.pddl.sexpr import SECTIONS, Atom, SList
from cdp_symbolic.pddl.source import Source

Node = Atom | SList

# PDDL's (and UP's grammar's) section order; actions and friends come last.
DOMAIN_ORDER = {
    k: i
    for i, k in enumerate(
        ":requirements :types :constants :predicates :functions :constraints".split()
    )
}
PROBLEM_ORDER = {
    k: i
    for i, k in enumerate(":domain :requirements :objects :init :goal :constraints :metric".split())
}
ONCE = frozenset(DOMAIN_ORDER) | frozenset(PROBLEM_ORDER)
BELONGS = {
    "domain": frozenset(DOMAIN_ORDER)
    | {":action", ":durative-action", ":derived", ":process", ":event", ":task", ":method"},
    "problem": frozenset(PROBLEM_ORDER) | {":htn"},
}
ACTION_FIELDS = (":parameters", ":precondition", ":effect")


@dataclass(frozen=True, slots=True)
class Typed:
    """A declared name with its type: a parameter, constant, object, or a type and its parent."""

    name: str
    type: str
    at: int
    type_at: int | None  # None when the type defaulted to ``object``


@dataclass(frozen=True, slots=True)
class Signature:
    """A predicate or action name with its typed parameters."""

    name: str
    at: int
    params: tuple[Typed, ...]


@dataclass(frozen=True, slots=True)
class ActionOutline:
    """One ``(:action ...)``: its signature and the precondition and effect formulas."""

    sig: Signature
    start: int
    precondition: Node | None
    effect: Node | None


@dataclass(frozen=True, slots=True)
class DomainOutline:
    """What a domain file declares."""

    name: str
    sections: tuple[SList, ...]
    types: tuple[Typed, ...]
    constants: tuple[Typed, ...]
    predicates: tuple[Signature, ...]
    actions: tuple[ActionOutline, ...]


@dataclass(frozen=True, slots=True)
class ProblemOutline:
    """What a problem file declares."""

    name: str
    domain: Atom | None
    sections: tuple[SList, ...]
    objects: tuple[Typed, ...]
    init: tuple[Node, ...]
    goal: Node | None


class _Lift:
    """Lifts the sections of one file, raising at the offending token."""

    def __init__(self, src: Source) -> None:
        self.src = src

    def header(self, top: SList, kind: str) -> tuple[str, tuple[SList, ...]]:
        """``(define (KIND NAME) SECTION...)`` -> NAME and the sections."""
        items = top.items
        named = items[1] if len(items) > 1 else None
        if (
            top.head != "define"
            or not isinstance(named, SList)
            or named.head not in ("domain", "problem")
            or len(named.items) != 2
            or not isinstance(named.items[1], Atom)
        ):
            raise self.src.error(f"expected '(define ({kind} NAME) ...)'", top.start)
        if named.head != kind:
            raise self.src.error(
                f"this is a {named.head} file, expected a {kind} file", named.start
            )
        order = DOMAIN_ORDER if kind == "domain" else PROBLEM_ORDER
        sections: list[SList] = []
        for item in items[2:]:
            if not isinstance(item, SList) or item.head not in SECTIONS:
                word = item.head if isinstance(item, SList) else item.text
                hint = suggest(word or "", SECTIONS)
                raise self.src.error(
                    f"expected a section like '(:action ...)', found '{word}'",
                    item.start,
                    hint=hint,
                )
            if item.head not in BELONGS[kind]:
                other = "problem" if kind == "domain" else "domain"
                raise self.src.error(
                    f"'({item.head}' belongs in a {other} file, not in a {kind} file", item.start
                )
            rank = order.get(item.head or "", len(order))
            later = [s for s in sections if order.get(s.head or "", len(order)) > rank]
            if later:
                raise self.src.error(
                    f"'({item.head}' must come before '({later[0].head}' (PDDL's section order)",
                    item.start,
                )
            if item.head in ONCE and any(s.head == item.head for s in sections):
                raise self.src.error(f"'({item.head}' appears twice", item.start)
            sections.append(item)
        return self.name(named.items[1], ()), tuple(sections)

    def name(self, atom: Atom, trail: tuple[str, ...], variable: bool = False) -> str:
        """A PDDL name (a letter, then letters, digits, '-' or '_'), or ``?name``."""
        pattern = r"\?[a-z][a-z0-9_-]*" if variable else r"[a-z][a-z0-9_-]*"
        if not re.fullmatch(pattern, atom.text):
            what = "variable" if variable else "name"
            raise self.src.error(
                f"'{atom.text}' is not a valid PDDL {what}",
                atom.start,
                hint="names start with a letter, then letters, digits, '-' or '_'",
                trail=trail,
            )
        return atom.text

    def typed_list(self, items: tuple[Node, ...], trail: tuple[str, ...]) -> tuple[Typed, ...]:
        """``a b - t c`` -> a:t, b:t, c:object (PDDL's typed-list syntax)."""
        done: list[Typed] = []
        pending: list[Atom] = []
        # "?x -ball" means "?x - ball" to UP's grammar (and pddlgym's domains rely on it)
        items = tuple(
            part
            for item in items
            for part in (
                (Atom("-", item.start), Atom(item.text[1:], item.start + 1))
                if isinstance(item, Atom) and item.text[:1] == "-" and len(item.text) > 1
                else (item,)
            )
        )
        i = 0
        while i < len(items):
            item = items[i]
            if isinstance(item, Atom) and item.text == "-":
                kind = items[i + 1] if i + 1 < len(items) else None
                if isinstance(kind, SList) and kind.head == "either":
                    raise self.src.error(
                        "'either' types are not supported",
                        kind.start,
                        trail=trail,
                        kind=UnsupportedError,
                    )
                if not isinstance(kind, Atom) or not pending:
                    raise self.src.error("expected 'NAME... - TYPE'", item.start, trail=trail)
                self.name(kind, trail)
                done += [Typed(a.text, kind.text, a.start, kind.start) for a in pending]
                pending, i = [], i + 2
                continue
            if not isinstance(item, Atom):
                raise self.src.error("expected a name, found a list", item.start, trail=trail)
            self.name(item, trail, variable=item.text.startswith("?"))
            pending.append(item)
            i += 1
        return tuple(done + [Typed(a.text, "object", a.start, None) for a in pending])

    def signature(self, node: Node, trail: tuple[str, ...]) -> Signature:
        if not isinstance(node, SList) or node.head is None:
            raise self.src.error("expected '(NAME ?param - type ...)'", node.start, trail=trail)
        assert isinstance(node.items[0], Atom)
        name = self.name(node.items[0], trail)
        return Signature(name, node.items[0].start, self.typed_list(node.items[1:], trail))

    def action(self, node: SList) -> ActionOutline:
        """``(:action NAME :parameters (...) [:precondition F] [:effect E])``, in that order."""
        if len(node.items) < 2 or not isinstance(node.items[1], Atom):
            raise self.src.error("expected '(:action NAME :parameters (...) ...)'", node.start)
        name = node.items[1]
        trail = (f"action {name.text}",)
        self.name(name, trail)
        fields: dict[str, Node] = {}
        rest = node.items[2:]
        for key, value in zip(rest[::2], rest[1::2], strict=False):
            word = key.text if isinstance(key, Atom) else "(...)"
            if word not in ACTION_FIELDS:
                hint = suggest(word, ACTION_FIELDS)
                raise self.src.error(
                    f"unexpected '{word}' in an action", key.start, hint=hint, trail=trail
                )
            later = [k for k in fields if ACTION_FIELDS.index(k) > ACTION_FIELDS.index(word)]
            if later or word in fields:
                raise self.src.error(
                    f"'{word}' is out of place: expected the order"
                    f" {' '.join(ACTION_FIELDS)}, each once",
                    key.start,
                    trail=trail,
                )
            fields[word] = value
        if len(rest) % 2:
            raise self.src.error(
                f"'{rest[-1].text if isinstance(rest[-1], Atom) else '(...)'}' has no value",
                rest[-1].start,
                trail=trail,
            )
        params = fields.get(":parameters")
        if not isinstance(params, SList):
            raise self.src.error(
                "expected ':parameters (?x - type ...)' after the action name",
                (params or name).start,
                trail=trail + ("parameters",),
            )
        typed = self.typed_list(params.items, trail + ("parameters",))
        sig = Signature(name.text, name.start, typed)
        return ActionOutline(sig, node.start, fields.get(":precondition"), fields.get(":effect"))


def outline_domain(top: SList, src: Source) -> DomainOutline:
    """Lift the declarations out of a parsed domain file."""
    lift = _Lift(src)
    name, sections = lift.header(top, "domain")
    types: list[Typed] = []
    constants: list[Typed] = []
    predicates: list[Signature] = []
    actions: list[ActionOutline] = []
    for sec in sections:
        if sec.head == ":types":
            types += lift.typed_list(sec.items[1:], ("types",))
        elif sec.head == ":constants":
            constants += lift.typed_list(sec.items[1:], ("constants",))
        elif sec.head == ":predicates":
            predicates += [lift.signature(p, ("predicates",)) for p in sec.items[1:]]
        elif sec.head == ":action":
            actions.append(lift.action(sec))
    return DomainOutline(
        name, sections, tuple(types), tuple(constants), tuple(predicates), tuple(actions)
    )


def outline_problem(top: SList, src: Source) -> ProblemOutline:
    """Lift the declarations out of a parsed problem file."""
    lift = _Lift(src)
    name, sections = lift.header(top, "problem")
    domain: Atom | None = None
    objects: list[Typed] = []
    init: list[Node] = []
    goal: Node | None = None
    for sec in sections:
        if sec.head == ":domain" and len(sec.items) == 2 and isinstance(sec.items[1], Atom):
            domain = sec.items[1]
        elif sec.head == ":objects":
            objects += lift.typed_list(sec.items[1:], ("objects",))
        elif sec.head == ":init":
            facts = sec.items[1:]
            if len(facts) == 1 and isinstance(facts[0], SList) and facts[0].head == "and":
                facts = facts[0].items[1:]
            init += facts
        elif sec.head == ":goal" and len(sec.items) == 2:
            goal = sec.items[1]
    return ProblemOutline(name, domain, sections, tuple(objects), tuple(init), goal)
