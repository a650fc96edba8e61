"""Tiny s-expression reader for steps ``(pour yogurt blender)`` and ground conditions."""

from __future__ import annotations

import re

_TOKEN = re.compile(r"\(|\)|[^\s()]+")

SExpr = str | list["SExpr"]


class SExprError(ValueError):
    """Malformed s-expression; the message says what was expected."""


def parse(text: str) -> SExpr:
    """Parse one s-expression (atoms are lower-cased, as PDDL is case-insensitive).

    An explicit stack of open lists, not recursion: any nesting depth reads.
    """
    tokens = _TOKEN.findall(text)
    if not tokens:
        raise SExprError("expected an s-expression like (gather oats), found nothing")
    if tokens[0] == ")":
        raise SExprError("expected '(' or a name, found ')'")
    if tokens[0] != "(":
        expr: SExpr = tokens[0].lower()
        end = 1
    else:
        open_lists: list[list[SExpr]] = [[]]
        end = 1
        while open_lists:
            if end >= len(tokens):
                raise SExprError("expected ')', found end of text")
            tok = tokens[end]
            end += 1
            if tok == "(":
                inner: list[SExpr] = []
                open_lists[-1].append(inner)
                open_lists.append(inner)
            elif tok == ")":
                expr = open_lists.pop()
            else:
                open_lists[-1].append(tok.lower())
    if end != len(tokens):
        raise SExprError(f"expected end of text after the expression, found {tokens[end]!r}")
    return expr


def _short(text: str) -> str:
    """At most 60 characters of ``text``, for messages."""
    return text if len(text) <= 60 else text[:57] + "..."


def parse_step(text: str) -> tuple[str, tuple[str, ...]]:
    """``"(pour yogurt blender)"`` -> ``("pour", ("yogurt", "blender"))``."""
    expr = parse(text)
    if not isinstance(expr, list) or not expr or any(isinstance(x, list) for x in expr):
        raise SExprError(f"expected a step like (gather oats), found {_short(text)!r}")
    return expr[0], tuple(expr[1:])  # type: ignore[return-value]


def render(expr: SExpr) -> str:
    if isinstance(expr, str):
        return expr
    out: list[str] = []
    todo: list[SExpr | None] = [expr]  # None closes a list
    while todo:
        e = todo.pop()
        if e is None:
            out.append(")")
        elif isinstance(e, str):
            out.append(e if not out or out[-1].endswith("(") else " " + e)
        else:
            out.append("(" if not out or out[-1].endswith("(") else " (")
            todo.append(None)
            todo.extend(reversed(e))
    return "".join(out)


def parse_condition(text: str) -> tuple[tuple[bool, str], ...]:
    """A ground conjunction of atoms and negated atoms -> ``((positive, atom), ...)``."""
    expr = parse(text)
    out: list[tuple[bool, str]] = []
    todo: list[tuple[SExpr, bool]] = [(expr, True)]
    while todo:
        e, positive = todo.pop()
        if not isinstance(e, list) or not e:
            raise SExprError(f"expected an atom like (in oats pan), found {_short(render(e))!r}")
        head = e[0]
        if head == "and" and positive:
            todo.extend((x, True) for x in reversed(e[1:]))
        elif head == "not" and len(e) == 2:
            todo.append((e[1], not positive))
        elif isinstance(head, str) and all(isinstance(x, str) for x in e):
            out.append((positive, render(e)))
        else:
            raise SExprError(f"expected a conjunction of ground atoms, found {_short(render(e))!r}")
    return tuple(out)
