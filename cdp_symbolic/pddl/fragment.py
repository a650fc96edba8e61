"""The supported PDDL fragment, and a refusal with a location for anything beyond it.

Supported: STRIPS with typing (type hierarchies), constants, negative preconditions,
equality in preconditions and goals, and unit action costs (every action has
``(increase (total-cost) 1)``, with ``(:metric minimize (total-cost))``). The grounded
task is a set of bitmask states, so conditional or quantified effects,
disjunction, numbers and time are refused rather than approximated.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

from cdp_symbolic.errors import CdpInputError, UnsupportedError, suggest
from cdp_symbolic.pddl.outline import DomainOutline, Node, ProblemOutline
from cdp_symbolic.pddl.sexpr import Atom, SList
from cdp_symbolic.pddl.source import Source

REFUSED_SECTIONS = {
    ":durative-action": "durative actions",
    ":derived": "derived predicates",
    ":constraints": "trajectory constraints",
    ":process": "processes",
    ":event": "events",
    ":task": "HTN tasks (write CC-HTN specs instead)",
    ":method": "HTN methods (write CC-HTN specs instead)",
    ":htn": "HTN task networks (write CC-HTN specs instead)",
}
REFUSED_REQUIREMENTS = frozenset(
    ":durative-actions :duration-inequalities :continuous-effects :timed-initial-literals"
    " :derived-predicates :preferences :constraints :hierarchy :method-preconditions"
    " :non-deterministic :probabilistic-effects :contingent".split()
)
# The flags the grounding honours: a bitmask STRIPS task with types, negative
# preconditions, equality and unit action costs (what the walk below lets through).
SUPPORTED_REQUIREMENTS = (
    ":strips",
    ":typing",
    ":negative-preconditions",
    ":equality",
    ":action-costs",
)
# The flags unified-planning's grammar accepts (the refused ones are caught first).
KNOWN_REQUIREMENTS = (
    frozenset(
        ":strips :typing :negative-preconditions :disjunctive-preconditions :equality"
        " :existential-preconditions :universal-preconditions :quantified-preconditions"
        " :conditional-effects :fluents :numeric-fluents :adl :action-costs"
        " :time".split()
    )
    | REFUSED_REQUIREMENTS
)
_REQUIREMENT_HINTS = {
    ":fluents": "unit action costs need only :action-costs",
    ":numeric-fluents": "unit action costs need only :action-costs",
    ":adl": "declare the parts used: :strips :typing :negative-preconditions :equality",
}
REFUSED_CONDITIONS = {
    "or": "disjunctive preconditions (or)",
    "imply": "implications (imply)",
    "exists": "existential quantifiers (exists)",
    "forall": "universal quantifiers (forall)",
    "when": "conditional effects (when)",
    "preference": "preferences",
    **{op: f"numeric comparisons ({op})" for op in ("<", ">", "<=", ">=")},
}
REFUSED_EFFECTS = {
    "when": "conditional effects (when)",
    "forall": "universal effects (forall)",
    "oneof": "non-deterministic effects (oneof)",
    "probabilistic": "probabilistic effects",
    "=": "equality in effects",
    **{op: f"numeric effects ({op})" for op in ("assign", "decrease", "scale-up", "scale-down")},
}
_COMPOUND = frozenset(("and", "or", "not", "imply", "exists", "forall", "when"))


class _Walk:
    """Walk the formulas of one file and refuse the first construct outside the fragment."""

    def __init__(self, src: Source) -> None:
        self.src = src

    def refuse(self, what: str, node: Node, trail: tuple[str, ...] = ()) -> CdpInputError:
        """Refuse ``what`` (an :class:`UnsupportedError`), located at ``node``."""
        return self.src.error(
            f"unsupported construct: {what}; the supported fragment is STRIPS with typing,"
            " constants, negative preconditions and equality",
            node.start,
            trail=trail,
            kind=UnsupportedError,
        )

    def terms(self, node: SList, trail: tuple[str, ...]) -> None:
        for arg in node.items[1:]:
            if isinstance(arg, SList):
                raise self.refuse("function terms (numeric or object fluents)", arg, trail)

    def condition(self, node: Node, trail: tuple[str, ...], negated: bool = False) -> None:
        if not isinstance(node, SList):
            raise self.src.error("expected a formula in parentheses", node.start, trail=trail)
        head = node.head
        if not node.items:
            return  # the empty precondition "()"
        if head is None:
            raise self.src.error("expected a formula such as '(pred ?x)'", node.start, trail=trail)
        if head in REFUSED_CONDITIONS:
            raise self.refuse(REFUSED_CONDITIONS[head], node, trail)
        if head == "and" and not negated:
            for child in node.items[1:]:
                self.condition(child, trail)
        elif head == "not" and not negated:
            if len(node.items) != 2:
                raise self.src.error(
                    "expected '(not FORMULA)' with one formula", node.start, trail=trail
                )
            inner = node.items[1]
            if isinstance(inner, SList) and inner.head in _COMPOUND:
                raise self.refuse(
                    "negated compound formulas (a disjunction in disguise)", node, trail
                )
            self.condition(inner, trail, negated=True)
        elif head in ("and", "not"):
            raise self.refuse("negated compound formulas (a disjunction in disguise)", node, trail)
        elif head == "=" and (
            len(node.items) != 3 or any(isinstance(a, SList) for a in node.items[1:])
        ):
            raise self.refuse("numeric fluents (= with a function term)", node, trail)
        else:
            self.terms(node, trail)

    def effect(self, node: Node, trail: tuple[str, ...]) -> None:
        if not isinstance(node, SList):
            raise self.src.error("expected an effect in parentheses", node.start, trail=trail)
        head = node.head
        if not node.items:
            return
        if head is None:
            raise self.src.error("expected an effect such as '(pred ?x)'", node.start, trail=trail)
        if head in REFUSED_EFFECTS:
            raise self.refuse(REFUSED_EFFECTS[head], node, trail)
        if head == "and":
            for child in node.items[1:]:
                self.effect(child, trail)
        elif head == "not":
            inner = node.items[1] if len(node.items) == 2 else None
            if isinstance(inner, SList) and inner.head == "=":
                raise self.refuse(REFUSED_EFFECTS["="], inner, trail)
            if not isinstance(inner, SList) or inner.head is None or inner.head in _COMPOUND:
                raise self.src.error(
                    "expected '(not (pred ...))' around one atom", node.start, trail=trail
                )
            self.terms(inner, trail)
        elif head == "increase":
            self.cost(node, trail)
        else:
            self.terms(node, trail)

    def cost(self, node: SList, trail: tuple[str, ...]) -> None:
        """Only ``(increase (total-cost) 1)``: unit costs are plan length."""
        target = node.items[1] if len(node.items) == 3 else None
        if not (isinstance(target, SList) and target.head == "total-cost"):
            raise self.refuse("numeric effects (increase)", node, trail)
        amount = node.items[2]
        if not (isinstance(amount, Atom) and _is_one(amount.text)):
            raise self.refuse("action costs other than 1", node, trail)


def _is_one(text: str) -> bool:
    return re.fullmatch(r"1(\.0*)?", text) is not None


def _check_sections(walk: _Walk, sections: Iterable[SList]) -> None:
    for sec in sections:
        if sec.head in REFUSED_SECTIONS:
            raise walk.refuse(REFUSED_SECTIONS[sec.head], sec)
        if sec.head == ":requirements":
            for flag in sec.items[1:]:
                if isinstance(flag, Atom) and flag.text in SUPPORTED_REQUIREMENTS:
                    continue
                if isinstance(flag, Atom) and flag.text in KNOWN_REQUIREMENTS:
                    raise walk.src.error(
                        f"unsupported requirement {flag.text}: the grounding honours only "
                        + " ".join(SUPPORTED_REQUIREMENTS),
                        flag.start,
                        trail=("requirements",),
                        hint=_REQUIREMENT_HINTS.get(flag.text),
                        kind=UnsupportedError,
                    )
                if not isinstance(flag, Atom) or flag.text not in KNOWN_REQUIREMENTS:
                    word = flag.text if isinstance(flag, Atom) else "(...)"
                    raise walk.src.error(
                        f"unknown requirement '{word}'",
                        flag.start,
                        hint=suggest(word, KNOWN_REQUIREMENTS),
                        trail=("requirements",),
                    )
        if sec.head == ":functions":
            for fn in sec.items[1:]:
                if isinstance(fn, SList) and (fn.head != "total-cost" or len(fn.items) > 1):
                    raise walk.refuse("numeric fluents (:functions)", fn, ("functions",))


def check_domain_fragment(domain: DomainOutline, src: Source) -> None:
    """Raise :class:`UnsupportedError` at the first construct outside the fragment."""
    walk = _Walk(src)
    _check_sections(walk, domain.sections)
    for action in domain.actions:
        trail = (f"action {action.sig.name}",)
        if action.precondition is not None:
            walk.condition(action.precondition, trail + ("precondition",))
        if action.effect is not None:
            walk.effect(action.effect, trail + ("effect",))
    costed = [_has_cost(a.effect) for a in domain.actions]
    if any(costed) and not all(costed):
        free = domain.actions[costed.index(False)]
        raise walk.refuse(
            "mixed action costs (some actions cost 1, this one 0)",
            Atom("", free.start),
            (f"action {free.sig.name}",),
        )


def _has_cost(node: Node | None) -> bool:
    if not isinstance(node, SList):
        return False
    if node.head == "and":
        return any(_has_cost(child) for child in node.items[1:])
    return node.head == "increase"


def check_problem_fragment(problem: ProblemOutline, src: Source) -> None:
    """Like :func:`check_domain_fragment`, for the init, goal and metric of a problem."""
    walk = _Walk(src)
    _check_sections(walk, problem.sections)
    for fact in problem.init:
        if not isinstance(fact, SList) or fact.head is None:
            raise walk.src.error(
                "expected a fact such as '(pred obj ...)'", fact.start, trail=("init",)
            )
        if fact.head == "=":
            target = fact.items[1] if len(fact.items) == 3 else None
            if not (isinstance(target, SList) and target.head == "total-cost"):
                raise walk.refuse("numeric fluents (=)", fact, ("init",))
        elif fact.head == "at" and len(fact.items) == 3 and isinstance(fact.items[2], SList):
            raise walk.refuse("timed initial literals", fact, ("init",))
        elif fact.head == "not":
            walk.condition(fact, ("init",))
        else:
            walk.terms(fact, ("init",))
    if problem.goal is not None:
        walk.condition(problem.goal, ("goal",))
    for sec in problem.sections:
        if sec.head == ":metric" and not (
            len(sec.items) == 3
            and isinstance(sec.items[1], Atom)
            and sec.items[1].text == "minimize"
            and isinstance(sec.items[2], SList)
            and sec.items[2].head == "total-cost"
        ):
            raise walk.refuse("metrics other than (minimize (total-cost))", sec, ("metric",))
