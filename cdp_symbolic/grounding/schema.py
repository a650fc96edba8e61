"""Action schemas as literal templates: what the grounder instantiates.

A unified-planning action becomes a :class:`Schema`: its parameters with their typed
candidate objects, the agent parameter, and its preconditions and effects as
templates over parameter positions, ready to be resolved under a binding.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from cdp_symbolic.errors import CdpInputError, UnsupportedError
from cdp_symbolic.grounding.task import format_step

AGENT_TYPE = "agent"

# A literal template: (positive?, predicate, args) where an arg is ("p", i) for the
# i-th parameter or ("o", name) for an object/constant.
Term = tuple[str, Any]
Literal = tuple[bool, str, tuple[Term, ...]]
EqTest = tuple[bool, Term, Term]


@dataclass(frozen=True, slots=True)
class Schema:
    name: str
    params: tuple[tuple[str, tuple[str, ...]], ...]  # (param name, candidate objects)
    agent_pos: int | None
    pre: tuple[Literal, ...]
    eqs: tuple[EqTest, ...]
    add: tuple[Literal, ...]
    delete: tuple[Literal, ...]


def is_agent_type(t: Any) -> bool:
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


def literals(
    node: Any,
    params: dict[str, int],
    where: str,
    lits: list[Literal],
    eqs: list[EqTest],
    positive: bool = True,
) -> None:
    """Flatten a conjunction of (negated) atoms and equalities."""
    if node.is_and() and positive:
        for arg in node.args:
            literals(arg, params, where, lits, eqs, positive)
    elif node.is_not():
        literals(node.arg(0), params, where, lits, eqs, not positive)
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


def lift_schema(problem: Any, action: Any) -> Schema:
    params = {p.name: i for i, p in enumerate(action.parameters)}
    where = f"action {action.name}"
    agent_pos = [i for i, p in enumerate(action.parameters) if is_agent_type(p.type)]
    if len(agent_pos) > 1:
        names = ", ".join(action.parameters[i].name for i in agent_pos)
        raise CdpInputError(
            f"action {action.name} has {len(agent_pos)} agent parameters "
            f"({names}); expected at most one"
        )
    pre: list[Literal] = []
    eqs: list[EqTest] = []
    for cond in action.preconditions:
        literals(cond, params, where, pre, eqs)
    add: list[Literal] = []
    delete: list[Literal] = []
    for eff in action.effects:
        if eff.is_conditional() or eff.is_forall():
            raise UnsupportedError(f"conditional or forall effect in {where}")
        if not eff.value.is_bool_constant():
            raise UnsupportedError(f"non-boolean effect in {where}")
        lit = (
            True,
            eff.fluent.fluent().name,
            tuple(_term(a, params, where) for a in eff.fluent.args),
        )
        (add if eff.value.bool_constant_value() else delete).append(lit)
    cands = tuple(
        (p.name, tuple(sorted(o.name for o in problem.objects(p.type)))) for p in action.parameters
    )
    return Schema(
        action.name,
        cands,
        agent_pos[0] if agent_pos else None,
        tuple(pre),
        tuple(eqs),
        tuple(add),
        tuple(delete),
    )


def resolve(term: Term, binding: list[str]) -> str:
    """The object a term stands for under ``binding`` (parameter values by position)."""
    return binding[term[1]] if term[0] == "p" else term[1]


def ground_atom(pred: str, args: tuple[Term, ...], binding: list[str]) -> str:
    """The ground atom of a literal template under ``binding``: ``(in oats pan)``."""
    return format_step(pred, (resolve(t, binding) for t in args))
