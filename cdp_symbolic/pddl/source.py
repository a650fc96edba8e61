"""One PDDL file's text and path: every stage turns offsets into ``path:line:col`` errors here."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cdp_symbolic.errors import CdpInputError, line_col_of


@dataclass(frozen=True, slots=True)
class Source:
    """The decoded text of the file at ``path``."""

    text: str
    path: Path

    @classmethod
    def read(cls, path: Path) -> Source:
        """The file, decoded as UTF-8 (a BOM is dropped); errors carry a location."""
        try:
            data = path.read_bytes()
        except OSError as err:
            raise CdpInputError(f"cannot read file: {err.strerror}", path) from err
        try:
            return cls(data.decode("utf-8-sig"), path)
        except UnicodeDecodeError as err:
            line = data.count(b"\n", 0, err.start) + 1
            line_start = data.rfind(b"\n", 0, err.start) + 1
            col = len(data[line_start : err.start].decode("utf-8", errors="replace")) + 1
            raise CdpInputError(
                f"not valid UTF-8: byte 0x{data[err.start]:02x} cannot be decoded",
                path,
                line,
                col,
                hint="save the file as UTF-8",
            ) from err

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
