"""One PDDL file's text and path: every stage turns offsets into ``path:line:col`` errors here."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cdp_symbolic.errors import CdpInputError, line_col_of
from cdp_symbolic.textfile import read_text

# Largest domain or problem file read. unified-planning needs about a minute a
# megabyte (5 MB: 199 s), and its memory grows with the text too.
MAX_PDDL_BYTES = 2_000_000


@dataclass(frozen=True, slots=True)
class Source:
    """The decoded text of the file at ``path``."""

    text: str
    path: Path

    @classmethod
    def read(cls, path: Path, max_bytes: int = MAX_PDDL_BYTES) -> Source:
        """The file, read with :func:`~cdp_symbolic.textfile.read_text`'s guard (a regular
        file of at most ``max_bytes`` bytes, UTF-8, a BOM dropped); errors carry a location."""
        return cls(read_text(path, limit=max_bytes, what="PDDL file"), path)

    def where(self, offset: int) -> str:
        """``line:col`` of a character offset."""
        line, col = line_col_of(self.text, offset)
        return f"{line}:{col}"

    def error(
        self,
        message: str,
        offset: int | None,
        *,
        hint: str | None = None,
        trail: tuple[str, ...] = (),
        kind: type[CdpInputError] = CdpInputError,
    ) -> CdpInputError:
        """A ``kind`` error at ``offset`` (None: the file as a whole)."""
        line, col = line_col_of(self.text, offset) if offset is not None else (None, None)
        return kind(message, self.path, line, col, hint=hint, trail=trail)
