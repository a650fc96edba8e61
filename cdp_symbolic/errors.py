"""Input errors with a location: every bad file the toolkit reads ends up here.

The CLI turns a :class:`CdpInputError` into one ``path:line:col: message`` line on
stderr and exit code 2; library code never prints or exits.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True, slots=True)
class Location:
    """Where in which file a problem sits (line and column are 1-based)."""

    path: Path | str | None = None
    line: int | None = None
    col: int | None = None

    def __str__(self) -> str:
        parts = [str(self.path) if self.path is not None else "<input>"]
        if self.line is not None:
            parts.append(str(self.line))
            if self.col is not None:
                parts.append(str(self.col))
        return ":".join(parts)


class CdpError(Exception):
    """Base class of the toolkit's own errors."""


@dataclass(eq=False)
class CdpInputError(CdpError):
    """A user-supplied file or argument is wrong.

    ``trail`` is a Fast-Downward-style breadcrumb ("action pour -> precondition"),
    ``hint`` an optional suggestion ("did you mean (gather strawberries)?"). ``param``
    names the bad argument by its Python parameter name (``"epsilon"``); it stands in
    for the location, and the CLI shows it as the flag (``--epsilon``).
    """

    message: str
    path: Path | str | None = None
    line: int | None = None
    col: int | None = None
    hint: str | None = None
    trail: tuple[str, ...] = field(default=())
    param: str | None = None

    def __post_init__(self) -> None:
        Exception.__init__(self, self.render())

    def __reduce__(self):
        return (
            type(self),
            (self.message, self.path, self.line, self.col, self.hint, self.trail, self.param),
        )

    @property
    def location(self) -> Location:
        return Location(self.path, self.line, self.col)

    def render(self) -> str:
        text = f"{self.location if self.param is None else self.param}: error: "
        if self.trail:
            text += " -> ".join(self.trail) + ": "
        text += self.message
        if self.hint:
            text += f" ({self.hint})"
        return text

    def __str__(self) -> str:
        return self.render()


class UnsupportedError(CdpInputError):
    """The input uses a PDDL construct outside the supported fragment."""


def line_col_of(text: str, offset: int) -> tuple[int, int]:
    """1-based line and column of a character offset in ``text``."""
    line = text.count("\n", 0, offset) + 1
    col = offset - (text.rfind("\n", 0, offset) + 1) + 1
    return line, col


def suggest(word: str, candidates: list[str] | tuple[str, ...] | set[str]) -> str | None:
    """A "did you mean X?" hint for a misspelt name, or None.

    Case is ignored when comparing (``CDP`` finds ``cdp``, which difflib alone does
    not); the hint spells the candidate as it is defined.
    """
    import difflib

    spelled: dict[str, str] = {}
    for c in sorted(candidates):
        spelled.setdefault(c.lower(), c)
    close = difflib.get_close_matches(word.lower(), list(spelled), n=1, cutoff=0.6)
    return f"did you mean {spelled[close[0]]}?" if close else None
