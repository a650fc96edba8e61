"""Semantic checks with a location: declared names, arities, types and agent parameters.

unified-planning detects most of these itself, but reports the span of a whole
expression, in no particular file, sometimes as a bare ``KeyError``. Checking the
outline first gives ``path:line:col`` at the offending token, a breadcrumb trail and a
did-you-mean hint. Runs after the fragment check, so formulas are conjunctions of
literals and equalities.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping

from cdp_symbolic.errors import suggest
from cdp_symbolic.pddl.outline import DomainOutline, Node, ProblemOutline, Signature, Typed
from cdp_symbolic.pddl.sexpr import Atom, SList
from cdp_symbolic.pddl.source import Source

AGENT_TYPE = "agent"


def literals(node: Node | None) -> Iterator[SList]:
    """The atoms and equalities of a conjunction of literals (costs are skipped)."""
    if not isinstance(node, SList) or not node.items:
        return
    if node.head in ("and", "not"):
        for child in node.items[1:]:
            yield from literals(child)
    elif node.head != "increase":
        yield node


class _Checker:
    """Name tables of one domain, and the file being checked (``src``)."""

    def __init__(self, domain: DomainOutline, src: Source) -> None:
        self.src = src
        self.parents: dict[str, str | None] = {"object": None}
        for t in domain.types:
            self.parents.setdefault(t.name, t.type if t.name != "object" else None)
        self.predicates = {p.name: p for p in domain.predicates}
        self.objects: dict[str, str] = {c.name: c.type for c in domain.constants}

    def is_subtype(self, kind: str, ancestor: str) -> bool:
        seen: set[str] = set()
        current: str | None = kind
        while current is not None and current not in seen:
            if current == ancestor or ancestor == "object":
                return True
            seen.add(current)
            current = self.parents.get(current)
        return False

    def types_known(self, decls: tuple[Typed, ...], trail: tuple[str, ...]) -> None:
        for d in decls:
            if d.type not in self.parents:
                raise self.src.error(
                    f"unknown type '{d.type}'",
                    d.type_at or d.at,
                    trail=trail,
                    hint=suggest(d.type, self.parents),
                )

    def declare_objects(self, decls: tuple[Typed, ...], trail: tuple[str, ...]) -> None:
        for d in decls:
            if d.name in self.objects:
                raise self.src.error(f"'{d.name}' is declared twice", d.at, trail=trail)
            if d.name in self.predicates:
                # UP resolves a bare name to the predicate first and then fails on arity
                raise self.src.error(
                    f"object '{d.name}' has the name of a predicate",
                    d.at,
                    trail=trail,
                    hint="rename one of them: unified-planning cannot tell them apart",
                )
            self.objects[d.name] = d.type

    def literal(self, atom: SList, scope: Mapping[str, str], trail: tuple[str, ...]) -> None:
        """Check one atom or equality against the declarations; ``scope`` maps ?vars to types."""
        args = [a for a in atom.items[1:] if isinstance(a, Atom)]
        kinds = [self.term(a, scope, trail) for a in args]
        if atom.head == "=":
            return
        name = atom.head or ""
        pred = self.predicates.get(name)
        if pred is None:
            raise self.src.error(
                f"undeclared predicate '{name}'",
                atom.items[0].start,
                trail=trail,
                hint=suggest(name, self.predicates),
            )
        if len(args) != len(pred.params):
            declared = " ".join([name] + [f"{p.name} - {p.type}" for p in pred.params])
            plural = "" if len(args) == 1 else "s"
            raise self.src.error(
                f"predicate {name}/{len(pred.params)} used with {len(args)} argument{plural}",
                atom.start,
                trail=trail,
                hint=f"declared as ({declared})",
            )
        for i, (arg, kind, param) in enumerate(zip(args, kinds, pred.params, strict=True), 1):
            if not self.is_subtype(kind, param.type):
                raise self.src.error(
                    f"argument {i} of {name} must be of type {param.type},"
                    f" but {arg.text} is of type {kind}",
                    arg.start,
                    trail=trail,
                )

    def term(self, arg: Atom, scope: Mapping[str, str], trail: tuple[str, ...]) -> str:
        """The type of a variable or object, or an error naming the unknown one."""
        if arg.text.startswith("?"):
            if arg.text in scope:
                return scope[arg.text]
            where = f"a parameter of {trail[0]}" if scope else "allowed here (no parameters)"
            raise self.src.error(
                f"'{arg.text}' is not {where}",
                arg.start,
                trail=trail,
                hint=suggest(arg.text, scope),
            )
        if arg.text not in self.objects:
            raise self.src.error(
                f"unknown object '{arg.text}'",
                arg.start,
                trail=trail,
                hint=suggest(arg.text, self.objects),
            )
        return self.objects[arg.text]


def _check_hierarchy(checker: _Checker, types: tuple[Typed, ...]) -> None:
    seen: set[str] = set()
    for t in types:
        if t.name in seen:
            raise checker.src.error(f"type '{t.name}' is declared twice", t.at, trail=("types",))
        seen.add(t.name)
    checker.types_known(types, ("types",))
    for t in types:
        if t.name != "object" and checker.is_subtype(t.type, t.name):
            raise checker.src.error(f"type '{t.name}' is its own ancestor", t.at, trail=("types",))


def _check_agents(checker: _Checker, sig: Signature, trail: tuple[str, ...]) -> None:
    """A step is done by one agent: at most one parameter of type agent (or a subtype)."""
    agents = [p for p in sig.params if checker.is_subtype(p.type, AGENT_TYPE)]
    if len(agents) > 1:
        where = " and ".join(f"{p.name} at {checker.src.where(p.at)}" for p in agents)
        raise checker.src.error(
            f"action {sig.name} has {len(agents)} agent parameters ({where}):"
            f" at most one parameter may be of type {AGENT_TYPE}",
            sig.at,
            trail=trail,
            hint="a step is done by one agent; make the others non-agent objects",
        )


def check_agents(domain: DomainOutline, src: Source) -> None:
    """Every action has exactly one agent parameter: a step is one agent's ground action
    with that argument removed (``htn_specs/README.md``), and every command that plays
    or evaluates needs to know who does it. Run after :func:`check_domain` (which
    refuses two agent parameters), for domain folders only: pddlgym's domains, read as
    plain PDDL, have no agents."""
    checker = _Checker(domain, src)
    for action in domain.actions:
        sig = action.sig
        if any(checker.is_subtype(p.type, AGENT_TYPE) for p in sig.params):
            continue
        what = (
            "no parameters"
            if not sig.params
            else "no parameter of type "
            + AGENT_TYPE
            + " ("
            + " ".join(f"{p.name} - {p.type}" for p in sig.params)
            + ")"
        )
        raise src.error(
            f"{what}: every action needs exactly one agent parameter (the agent that"
            " does the step)",
            sig.at,
            trail=(f"action {sig.name}", "parameters"),
            hint=f"add '?a - {AGENT_TYPE}' to its :parameters (by convention the last)"
            + ("" if AGENT_TYPE in checker.parents else f" and declare the type {AGENT_TYPE}"),
        )


def check_domain(domain: DomainOutline, src: Source) -> None:
    """Types, constants, predicates and action bodies refer only to declared names."""
    checker = _Checker(domain, src)
    _check_hierarchy(checker, domain.types)
    checker.types_known(domain.constants, ("constants",))
    checker.objects = {}  # re-declared one by one to catch duplicates
    checker.declare_objects(domain.constants, ("constants",))
    seen: set[str] = set()
    for pred in domain.predicates:
        if pred.name in seen:
            raise checker.src.error(
                f"predicate '{pred.name}' is declared twice", pred.at, trail=("predicates",)
            )
        seen.add(pred.name)
        checker.types_known(pred.params, ("predicates", f"predicate {pred.name}"))
    names: set[str] = set()
    for action in domain.actions:
        sig, trail = action.sig, (f"action {action.sig.name}",)
        if sig.name in names:
            raise checker.src.error(f"action '{sig.name}' is declared twice", sig.at, trail=trail)
        names.add(sig.name)
        checker.types_known(sig.params, trail + ("parameters",))
        scope = {p.name: p.type for p in sig.params}
        if len(scope) != len(sig.params):
            raise checker.src.error(
                "a parameter name is used twice", sig.at, trail=trail + ("parameters",)
            )
        _check_agents(checker, sig, trail + ("parameters",))
        for part, formula in (("precondition", action.precondition), ("effect", action.effect)):
            for atom in literals(formula):
                checker.literal(atom, scope, trail + (part,))


def check_problem(problem: ProblemOutline, domain: DomainOutline, src: Source) -> None:
    """The problem names its domain, and its objects, init and goal fit the domain."""
    checker = _Checker(domain, src)
    if problem.domain is not None and problem.domain.text != domain.name:
        raise checker.src.error(
            f"the problem is for domain '{problem.domain.text}'",
            problem.domain.start,
            trail=("domain",),
            hint=f"the domain file defines '{domain.name}'",
        )
    for section in ("init", "goal"):
        if not any(sec.head == f":{section}" for sec in problem.sections):
            raise src.error(f"the problem has no '(:{section} ...)' section", None)
    checker.types_known(problem.objects, ("objects",))
    checker.declare_objects(problem.objects, ("objects",))
    for fact in problem.init:
        for atom in literals(fact):
            if atom.head != "=":  # (= (total-cost) 0) passed the fragment check
                checker.literal(atom, {}, ("init",))
    for atom in literals(problem.goal):
        checker.literal(atom, {}, ("goal",))
