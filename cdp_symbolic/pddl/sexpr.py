"""Read a PDDL file into an s-expression tree that remembers where every token sits.

unified-planning's pyparsing grammar reports a missing ``)`` wherever the grammar
first stumbles, often one section later. This small reader runs first, on the text
:meth:`~cdp_symbolic.pddl.source.Source.read` decoded (bad UTF-8 gets a line and
column there): it refuses empty files, and for unbalanced parentheses names the paren
that never closed. Nesting is bounded by :data:`MAX_DEPTH`: unified-planning's
recursive grammar (and every recursive walk over formulas after it) would otherwise
end in a ``RecursionError`` on a deep file.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.pddl.source import Source

# Sections that only ever appear directly inside ``(define ...)``.
SECTIONS = frozenset(
    ":requirements :types :constants :predicates :functions :action :durative-action"
    " :derived :constraints :process :event :task :method :domain :objects :init"
    " :goal :metric :htn".split()
)
# Keywords that only ever appear directly inside an action.
ACTION_KEYS = frozenset(":parameters :precondition :effect :duration :condition".split())
# Deepest list nesting accepted, ``(define`` being level 1. Real domains stay below 10
# (pddlgym's deepest: 8); unified-planning 1.3's grammar overflows Python's default
# recursion limit near 48.
MAX_DEPTH = 32


@dataclass(frozen=True, slots=True)
class Atom:
    """A name, variable, keyword or number; ``text`` is lower-cased (PDDL ignores case)."""

    text: str
    start: int


@dataclass(frozen=True, slots=True)
class SList:
    """A parenthesised list; ``start`` is the offset of ``(``, ``end`` is past ``)``."""

    items: tuple[Atom | SList, ...]
    start: int
    end: int

    @property
    def head(self) -> str | None:
        """The first item's text when it is an atom (``"and"``, ``":action"``, a predicate)."""
        first = self.items[0] if self.items else None
        return first.text if isinstance(first, Atom) else None


def _tokens(text: str) -> Iterator[tuple[str, int]]:
    """``(``, ``)`` and atoms with their offsets; ``;`` comments are skipped."""
    i, n = 0, len(text)
    while i < n:
        ch = text[i]
        if ch == ";":
            i = text.find("\n", i)
            i = n if i < 0 else i
        elif ch.isspace():
            i += 1
        elif ch in "()":
            yield ch, i
            i += 1
        else:
            j = i
            while j < n and not text[j].isspace() and text[j] not in "();":
                j += 1
            yield text[i:j], i
            i = j


_COMMENT = re.compile(r";[^\n]*")


def blank_comments(text: str) -> str:
    """``text`` with every ``;`` comment (to the end of its line) turned into spaces.

    What :func:`_tokens` skips, in the form unified-planning reads: its grammar takes a
    ``;`` glued to a name (``mug;comment``) as part of the name. Offsets, lines and
    columns stay those of the file."""
    return _COMMENT.sub(lambda m: " " * len(m.group()), text)


def _preview(items: list[Atom | SList], start: int) -> str:
    words = [item.text for item in items[:2] if isinstance(item, Atom)]
    return "(" + " ".join(words)


@dataclass(slots=True)
class _Reader:
    """One pass over the tokens with a stack of open lists."""

    src: Source
    stack: list[tuple[int, list[Atom | SList]]]

    def unclosed(self, depth: int, before: str, offset: int) -> CdpInputError:
        start, items = self.stack[depth]
        return self.src.error(
            f"'{_preview(items, start)}' is never closed:"
            f" expected ')' before '{before}' at {self.src.where(offset)}",
            start,
        )

    def check_atom(self, atom: Atom) -> None:
        """Section keywords and action keys reveal a missing ')' where it happened."""
        start, items = self.stack[-1]
        if not items and atom.text in SECTIONS and len(self.stack) > 2:
            raise self.unclosed(-2, "(" + atom.text, start)
        if not items or atom.text not in ACTION_KEYS:
            return
        heads = [its[0].text if its and isinstance(its[0], Atom) else None for _, its in self.stack]
        if heads[-1] in (":action", ":durative-action"):
            return
        if ":action" in heads or ":durative-action" in heads:
            raise self.unclosed(-1, atom.text, atom.start)
        if len(self.stack) == 1:
            raise self.src.error(
                f"'{atom.text}' outside of any action",
                atom.start,
                hint="is there one ')' too many before it?",
            )


def parse_sexpr(src: Source) -> SList:
    """Parse the one top-level ``(define ...)`` list, or raise at the first paren problem."""
    stack: list[tuple[int, list[Atom | SList]]] = []
    reader = _Reader(src, stack)
    top: SList | None = None
    for token, offset in _tokens(src.text):
        if top is not None:
            raise src.error(
                f"'{_preview(list(top.items), top.start)}' was closed at"
                f" {src.where(top.end - 1)}, but the file goes on with '{token}'",
                top.end - 1,
                hint="is there one ')' too many before this point?",
            )
        if token == "(":
            if len(stack) >= MAX_DEPTH:
                raise src.error(
                    f"lists nested more than {MAX_DEPTH} levels deep",
                    offset,
                    hint=f"at most {MAX_DEPTH} levels are supported;"
                    " nested (and ...) can be merged into one",
                )
            stack.append((offset, []))
        elif token == ")":
            if not stack:
                raise src.error("unexpected ')': no list is open here", offset)
            start, items = stack.pop()
            node = SList(tuple(items), start, offset + 1)
            if stack:
                stack[-1][1].append(node)
            else:
                top = node
        elif not stack:
            raise src.error(f"unexpected '{token}' outside of any parentheses", offset)
        else:
            atom = Atom(token.lower(), offset)
            reader.check_atom(atom)
            stack[-1][1].append(atom)
    if stack:
        start, items = stack[-1]
        raise src.error(
            f"'{_preview(items, start)}' is never closed: expected ')' before the end of the file",
            start,
        )
    if top is None:
        raise src.error("the file is empty: expected '(define ...)'", None)
    return top
