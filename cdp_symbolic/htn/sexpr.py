"""Tiny s-expression reader for steps ``(pour yogurt blender)`` and ground conditions."""

from __future__ import annotations

import re

_TOKEN = re.compile(r"\(|\)|[^\s()]+")

SExpr = str | list["SExpr"]


class SExprError(ValueError):
    """Malformed s-expression; the message says what was expected."""


def parse(text: str) -> SExpr:
    """Parse one s-expression (atoms are lower-cased, as PDDL is case-insensitive)."""
    tokens = _TOKEN.findall(text)
    if not tokens:
        raise SExprError("expected an s-expression like (gather oats), found nothing")
    pos = 0

    def rec() -> SExpr:
        nonlocal pos
        if pos >= len(tokens):
            raise SExprError("expected ')', found end of text")
        tok = tokens[pos]
        pos += 1
        if tok == ")":
            raise SExprError("expected '(' or a name, found ')'")
        if tok != "(":
            return tok.lower()
        out: list[SExpr] = []
        while True:
            if pos >= len(tokens):
                raise SExprError("expected ')', found end of text")
            if tokens[pos] == ")":
                pos += 1
                return out
            out.append(rec())

    expr = rec()
    if pos != len(tokens):
        raise SExprError(f"expected end of text after the expression, found {tokens[pos]!r}")
    return expr


def parse_step(text: str) -> tuple[str, tuple[str, ...]]:
    """``"(pour yogurt blender)"`` -> ``("pour", ("yogurt", "blender"))``."""
    expr = parse(text)
    if not isinstance(expr, list) or not expr or any(isinstance(x, list) for x in expr):
        raise SExprError(f"expected a step like (gather oats), found {text!r}")
    return expr[0], tuple(expr[1:])  # type: ignore[return-value]


def render(expr: SExpr) -> str:
    if isinstance(expr, str):
        return expr
    return "(" + " ".join(render(x) for x in expr) + ")"


def parse_condition(text: str) -> tuple[tuple[bool, str], ...]:
    """A ground conjunction of atoms and negated atoms -> ``((positive, atom), ...)``."""
    expr = parse(text)
    out: list[tuple[bool, str]] = []

    def lit(e: SExpr, positive: bool) -> None:
        if not isinstance(e, list) or not e:
            raise SExprError(f"expected an atom like (in oats pan), found {render(e)!r}")
        head = e[0]
        if head == "and" and positive:
            for x in e[1:]:
                lit(x, True)
        elif head == "not" and len(e) == 2:
            lit(e[1], not positive)
        elif isinstance(head, str) and all(isinstance(x, str) for x in e):
            out.append((positive, render(e)))
        else:
            raise SExprError(f"expected a conjunction of ground atoms, found {render(e)!r}")

    lit(expr, True)
    return tuple(out)
