"""Joint histories as text: ``"human:(gather oats), robot:(gather glass)"`` -> turns.

One small scanner, so that a mistake is reported where it is, as ``path:line:col``
with what was expected and what was found (a missing comma points at the turn after
it). ``path`` names where the text came from: ``--history``, a ``--history-file`` or
``<stdin>`` (``cdp belief --batch``: ``line`` is then the line's number).
"""

from __future__ import annotations

import os
import re
import stat
from dataclasses import dataclass
from pathlib import Path

from cdp_symbolic.errors import CdpInputError, line_col_of

# A history names each step once (a step without a spec bit, such as a move, may
# repeat), so a real one is a few kB; this bounds what a file or a stdin line may hold.
MAX_HISTORY_BYTES = 8_000_000
_NAME = re.compile(r"[A-Za-z_][\w-]*")
_SPACE = re.compile(r"\s*")
_TURN = re.compile(r"([A-Za-z_][\w-]*)\s*:\s*\(([^()]*)\)\s*")


@dataclass(frozen=True, slots=True)
class Turn:
    """One joint-history entry: ``agent`` did ``step``."""

    agent: str
    step: str

    def __str__(self) -> str:
        return f"{self.agent}:{self.step}"


@dataclass(frozen=True, slots=True)
class Located:
    """A turn and where its text starts: ``path:line:col`` (1-based)."""

    turn: Turn
    path: str | Path
    line: int
    col: int


def parse_history(text: str, path: str | Path = "--history", line: int = 1) -> list[Turn]:
    """``"human:(gather yogurt), robot:(gather glass)"`` -> turns (see :func:`parse_turns`)."""
    return [t.turn for t in parse_turns(text, path, line)]


def parse_turns(text: str, path: str | Path = "--history", line: int = 1) -> list[Located]:
    """Turns ``agent:(step args...)`` separated by commas (one trailing comma allowed;
    whitespace and newlines anywhere between tokens). Agents are lower-cased, steps
    normalised as ``(name arg ...)``. A mistake raises :class:`CdpInputError` at its
    ``path:line:col``, ``text`` starting at ``line``. Linear in the text (a regular
    expression per turn; the scanner that words the error runs only on a mistake)."""
    scan = _Scanner(text, path, line)
    turns: list[Located] = []
    pos, n = _SPACE.match(text).end(), len(text)
    while pos < n:
        m = _TURN.match(text, pos)
        if m is None:
            scan.pos = pos
            scan.turn()  # raises, naming what was expected where
            raise scan.error("expected a turn 'agent:(step ...)'", pos)  # pragma: no cover
        words = m.group(2).split()  # parse_step's reading of a flat step
        if not words:
            raise scan.error("expected a step like (gather oats), found '()'", m.start(2) - 1)
        step = "(" + " ".join(w.lower() for w in words) + ")"
        turns.append(Located(Turn(m.group(1).lower(), step), path, *scan.line_col(pos)))
        pos = m.end()
        if pos >= n:
            break
        if text[pos] != ",":
            scan.pos = pos
            scan.expect(",", "between turns (or the end of the history)")
        pos = _SPACE.match(text, pos + 1).end()
    return turns


class _Scanner:
    __slots__ = ("_line", "_line_start", "_seen", "path", "pos", "text")

    def __init__(self, text: str, path: str | Path, line: int) -> None:
        self.text, self.path, self.pos = text, path, 0
        # line_col's memo: newlines are counted once, up to the last offset asked
        self._line, self._line_start, self._seen = line, 0, 0

    def turn(self) -> None:
        """Read one turn from ``pos`` the slow way: what parse_turns' expression did not
        match raises here, at the first character that is wrong."""
        agent = self.name()
        self.skip_space()
        self.expect(":", f"after the agent name {agent!r}")
        self.skip_space()
        self.step()

    def skip_space(self) -> None:
        self.pos = _SPACE.match(self.text, self.pos).end()

    def line_col(self, offset: int) -> tuple[int, int]:
        """1-based line and column of ``offset``; offsets asked in increasing order
        cost one pass over the text in all."""
        if offset < self._seen:  # not met by the scanner's own calls
            line, col = line_col_of(self.text, offset)
            return line + self._line - self.text.count("\n", 0, self._seen) - 1, col
        text = self.text
        k = text.find("\n", self._seen, offset)
        while k != -1:
            self._line, self._line_start = self._line + 1, k + 1
            k = text.find("\n", k + 1, offset)
        self._seen = offset
        return self._line, offset - self._line_start + 1

    def error(self, message: str, offset: int) -> CdpInputError:
        line, col = self.line_col(offset)
        return CdpInputError(message, self.path, line, col)

    def found(self, offset: int) -> str:
        if offset >= len(self.text):
            return "the end of the history"
        rest = self.text[offset : offset + 31].split("\n", 1)[0]
        return repr(rest if len(rest) <= 30 else rest[:27] + "...")

    def expect(self, char: str, why: str) -> None:
        if self.text.startswith(char, self.pos):
            self.pos += 1
            return
        raise self.error(f"expected {char!r} {why}, found {self.found(self.pos)}", self.pos)

    def name(self) -> str:
        m = _NAME.match(self.text, self.pos)
        if m is None:
            raise self.error(
                f"expected a turn 'agent:(step ...)' (an agent name such as human), "
                f"found {self.found(self.pos)}",
                self.pos,
            )
        self.pos = m.end()
        return m.group()

    def step(self) -> str:
        text, start = self.text, self.pos
        if not text.startswith("(", start):
            raise self.error(
                f"expected '(' opening a step such as (gather oats), found {self.found(start)}",
                start,
            )
        end = start + 1
        while end < len(text) and text[end] not in "()":
            end += 1
        if end >= len(text):
            raise self.error(
                "expected ')' closing the step opened here, found the end of the history", start
            )
        if text[end] == "(":
            raise self.error("expected ')' closing the step, found '(' (steps do not nest)", end)
        self.pos = end + 1
        return text[start : end + 1]


def read_history_file(path: Path | str, max_bytes: int | None = None) -> str:
    """The text of a history file: a regular file (never a FIFO or device: they could
    block or never end) of at most ``max_bytes`` (default :data:`MAX_HISTORY_BYTES`)
    bytes, in UTF-8."""
    path = Path(path)
    max_bytes = MAX_HISTORY_BYTES if max_bytes is None else max_bytes
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as err:
        raise CdpInputError(f"cannot read the history file: {err.strerror}", path) from err
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise CdpInputError(
                "expected a regular file holding a history, found "
                + ("a folder" if stat.S_ISDIR(info.st_mode) else "a special file"),
                path,
            )
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(max_bytes + 1)
    except OSError as err:
        raise CdpInputError(f"cannot read the history file: {err.strerror}", path) from err
    finally:
        os.close(fd)
    if len(data) > max_bytes:
        raise CdpInputError(f"history file too large: over the {max_bytes:,}-byte limit", path)
    return decode(data, path, 1)


def decode(data: bytes, path: Path | str, line: int) -> str:
    """UTF-8 text (a BOM dropped), or an error at the first undecodable byte."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        at = line + data.count(b"\n", 0, err.start)
        line_start = data.rfind(b"\n", 0, err.start) + 1
        col = len(data[line_start : err.start].decode("utf-8", errors="replace")) + 1
        raise CdpInputError(
            f"not valid UTF-8: byte 0x{data[err.start]:02x} cannot be decoded", path, at, col
        ) from err
