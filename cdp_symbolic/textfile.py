"""Bounded reading of an input text file: a regular file, a size limit, UTF-8.

Spec and study files (and any other text input) are read through :func:`read_text`,
so that no path makes a command eat the machine or hang:

- only a regular file is read: a folder, a named pipe (``mkfifo``; opening it would
  wait for a writer), a device (``/dev/zero`` never ends) or a socket is refused, and
  so is anything under ``/proc``, ``/sys`` or ``/dev`` (their "regular" files report
  size 0 and may be endless);
- a file larger than ``limit`` bytes is refused, and at most ``limit + 1`` bytes are
  ever read (a file that grows while it is read is refused too);
- the bytes are decoded as UTF-8 (a BOM is dropped), an undecodable byte is reported
  at its ``path:line:col``.

:func:`check_file` is the same guard without the read, for callers that only need to
know a path is safe to read (hashing inputs, listing a folder).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from cdp_symbolic.errors import CdpInputError

PSEUDO_ROOTS = ("/proc", "/sys", "/dev")
"""Kernel file systems: never read as an input file (their sizes say nothing)."""

_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a named pipe (FIFO)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "a special file")


def _pseudo_root(path: Path) -> str | None:
    resolved = path.resolve()
    for root in PSEUDO_ROOTS:
        if resolved == Path(root) or Path(root) in resolved.parents:
            return root
    return None


def _refuse_kind(path: Path, mode: int, what: str) -> None:
    if not stat.S_ISREG(mode):
        raise CdpInputError(f"expected a regular {what}, found {_kind(mode)}", path)
    root = _pseudo_root(path)
    if root is not None:
        raise CdpInputError(
            f"expected a regular {what}, found a kernel pseudo-file under {root}", path
        )


def _too_large(path: Path, size: int | None, limit: int, what: str) -> CdpInputError:
    found = f"{size:,} bytes" if size is not None else "more than that"
    return CdpInputError(f"{what} too large: expected at most {limit:,} bytes, found {found}", path)


def check_file(path: Path | str, *, limit: int, what: str) -> int:
    """The size of ``path`` once it is known to be a readable regular file within
    ``limit`` bytes; else :class:`CdpInputError` naming what it found."""
    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError as err:
        raise CdpInputError(f"{what} not found", path) from err
    except OSError as err:
        raise CdpInputError(f"cannot read the {what}: {err.strerror}", path) from err
    _refuse_kind(path, st.st_mode, what)
    if st.st_size > limit:
        raise _too_large(path, st.st_size, limit, what)
    return st.st_size


def read_bytes(path: Path | str, *, limit: int, what: str) -> bytes:
    """The bytes of ``path`` under :func:`check_file`'s guard, read with a bound.

    The file is opened non-blocking and checked again on the open descriptor, so a
    path swapped for a pipe between the check and the open cannot hang the read.
    """
    path = Path(path)
    check_file(path, limit=limit, what=what)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as err:
        raise CdpInputError(f"cannot read the {what}: {err.strerror}", path) from err
    with os.fdopen(fd, "rb", buffering=0) as fh:
        _refuse_kind(path, os.fstat(fd).st_mode, what)
        chunks: list[bytes] = []
        left = limit + 1
        try:
            while left > 0:
                chunk = fh.read(min(left, 1 << 20))
                if not chunk:
                    break
                chunks.append(chunk)
                left -= len(chunk)
        except OSError as err:
            raise CdpInputError(f"cannot read the {what}: {err.strerror}", path) from err
    data = b"".join(chunks)
    if len(data) > limit:
        raise _too_large(path, None, limit, what)
    return data


def read_text(path: Path | str, *, limit: int, what: str) -> str:
    """:func:`read_bytes`, decoded as UTF-8 (a BOM is dropped); a bad byte is
    reported at its ``path:line:col``."""
    path = Path(path)
    data = read_bytes(path, limit=limit, what=what)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        line_start = data.rfind(b"\n", 0, err.start) + 1
        col = len(data[line_start : err.start].decode("utf-8", errors="replace")) + 1
        raise CdpInputError(
            f"expected UTF-8 text, found byte 0x{data[err.start]:02x}",
            path,
            line,
            col,
            hint="save the file as UTF-8",
        ) from err
