"""Safe, atomic, deterministic output: the one rule every command that writes obeys.

The rule (README, "Output folders"):

- A folder the toolkit writes carries a marker file, :data:`MARKER`, naming the
  command, the toolkit version, the files it wrote and the sha256 of each.
- An existing output path is replaced only when it is such a folder written by the
  same command, and only after the new content is complete (a sibling temporary
  folder, then two renames). A marked folder written by another command, or holding
  files the toolkit did not write, is replaced only with ``force``; an unmarked
  folder, a file, a symbolic link, ``.``, ``..``, ``''``, ``/``, a system folder and
  anything inside (or containing) the command's inputs are always refused.
- A single-file output (a plot, a GIF) never replaces a file of another type nor a
  file that another command's marker lists; an unlisted file of its type only with
  ``force``.
- Whatever is re-used (a compile's artifacts, a cache, a dataset, a model) is first
  checked against the marker's sha256 (:func:`verify_files`).
- Temporaries are named ``.<name>.tmp-<pid>-<random>``; a later run removes those
  whose process is gone (a run killed with SIGKILL leaves them behind).
- Folders and files honour the umask, as ``cp`` does.

Refusals raise :class:`OutputRefused` (an input error: exit 2, one line).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.textfile import read_bytes

MARKER = ".cdp-output.json"
MAX_MARKER_BYTES = 8_000_000
"""Largest marker read: its file list and their sha256 (a bigger one is not ours)."""
MAX_INPUT_BYTES = 8_000_000
"""Largest input file :func:`input_hash` reads: above every reader's own limit (PDDL
2 MB, specs and maps 1 MB), so a file it refuses would be refused by its reader too."""
TOOL = "cdp_symbolic"
SYSTEM_ROOTS = ("/proc", "/sys", "/dev")


class OutputRefused(CdpInputError):
    """An output path that the rule forbids writing; nothing was changed."""


class ArtifactMismatch(CdpInputError):
    """A file the toolkit wrote is not what it wrote (edited, damaged or missing)."""


# single-file outputs by kind: the signature their bytes start with
FILE_TYPES = {"png": b"\x89PNG\r\n\x1a\n", "gif": b"GIF8"}


@dataclass(frozen=True, slots=True)
class OutputPolicy:
    """Who is writing and what may not be touched.

    ``command`` names the writer in the marker; ``force`` lets a marked folder with
    extra files be replaced; ``protected`` are the command's inputs; ``option`` is the
    flag that named the path, for error messages.
    """

    command: str = "python-api"
    force: bool = False
    protected: tuple[Path, ...] = ()
    option: str = "--out"


# The CLI sets this once per command (``with output_policy(...)``); library callers that
# never set it get the strict default: no force, no protected inputs beyond the rule.
_POLICY: ContextVar[OutputPolicy] = ContextVar("cdp_output_policy", default=OutputPolicy())  # noqa: B039 - the policy is frozen


@contextlib.contextmanager
def output_policy(policy: OutputPolicy) -> Iterator[OutputPolicy]:
    token = _POLICY.set(policy)
    try:
        yield policy
    finally:
        _POLICY.reset(token)


def current_policy() -> OutputPolicy:
    return _POLICY.get()


def input_hash(files: Iterable[Path], options: dict[str, Any]) -> str:
    """sha256 over the input files' names and bytes plus the options that shape output.

    The files are taken in the order of their resolved paths, so that the hash does
    not depend on how a path was spelled (``domains/x`` or ``/abs/domains/x``).
    Each file is read with :func:`~cdp_symbolic.textfile.read_bytes`' guard: a regular
    file of at most :data:`MAX_INPUT_BYTES` bytes (a FIFO, a device, a ``/proc`` file or
    a huge file raises CdpInputError naming it, unread).
    """
    h = hashlib.sha256()
    for f in sorted((Path(p) for p in files), key=lambda p: p.resolve()):
        data = read_bytes(f, limit=MAX_INPUT_BYTES, what="input file")
        h.update(f.name.encode() + b"\0" + data + b"\0")
    h.update(json.dumps(options, sort_keys=True).encode())
    return h.hexdigest()


def dumps(obj: Any) -> str:
    """Canonical JSON: keys in insertion order (it is meaningful), indent 2, newline.

    NaN and infinities are refused (``ValueError``): a result is never NaN.
    """
    return json.dumps(obj, indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def jsonl(records: Iterable[Any]) -> str:
    """One compact JSON object per line (NaN refused, like :func:`dumps`)."""
    return "".join(json.dumps(r, ensure_ascii=False, allow_nan=False) + "\n" for r in records)


# ---------------------------------------------------------------------------------------
# the rule


def _umask() -> int:
    try:  # Linux: read it without changing it (os.umask would race with threads)
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except OSError:
        pass
    old = os.umask(0o022)
    os.umask(old)
    return old


def _is_within(path: Path, root: Path) -> bool:
    return path == root or root in path.parents


def read_marker(folder: Path) -> dict[str, Any] | None:
    """The marker of a folder the toolkit wrote, or None (also for a marker that is not
    a regular file of at most :data:`MAX_MARKER_BYTES` bytes: a FIFO is never opened
    for a blocking read)."""
    try:
        raw = read_bytes(Path(folder) / MARKER, limit=MAX_MARKER_BYTES, what="marker")
        data = json.loads(raw.decode("utf-8"))
    except (CdpInputError, ValueError):  # UnicodeDecodeError is a ValueError
        return None
    return data if isinstance(data, dict) and data.get("tool") == TOOL else None


def file_sha256(path: Path | str) -> str:
    """The sha256 of a file's bytes, read in blocks (datasets can be large)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(1 << 20):
            h.update(block)
    return h.hexdigest()


def verify_files(folder: Path | str, names: Iterable[str] | None = None) -> tuple[Path, str] | None:
    """None when each of ``names`` (default: every file the marker lists) has the
    sha256 that ``folder``'s marker records; else the first bad path and what is wrong.
    """
    folder = Path(folder)
    marker = read_marker(folder)
    if marker is None:
        return folder / MARKER, f"no readable {MARKER}: not a folder cdp_symbolic wrote"
    sums = marker.get("sha256")
    if not isinstance(sums, dict):
        return folder / MARKER, "the marker records no sha256 (written by an older cdp_symbolic)"
    listed = marker.get("files", [])
    for name in listed if names is None else names:
        path = folder / name
        want = sums.get(name)
        if not isinstance(want, str):
            return path, f"not among the files {MARKER} lists"
        try:
            got = file_sha256(path)
        except FileNotFoundError:
            return path, f"missing (listed in {MARKER})"
        except OSError as err:
            return path, f"unreadable: {err.strerror or err}"
        if got != want:
            return path, "differs from what cdp_symbolic wrote (sha256 mismatch: edited, damaged)"
    return None


def require_verified(folder: Path | str, names: Iterable[str] | None, hint: str) -> None:
    """Raise :class:`ArtifactMismatch` (exit 2, one line) unless :func:`verify_files`
    passes; ``hint`` says what to do (``"rebuild it with cdp dataset"``)."""
    bad = verify_files(folder, names)
    if bad is not None:
        raise ArtifactMismatch(f"{bad[1]}; refusing to use it", path=bad[0], hint=hint)


def _who(command: str | None) -> str:
    if command in (None, "python-api"):
        return "the Python API" if command else "an unknown command"
    return f"cdp {command}"


def _extra_files(folder: Path, marker: dict[str, Any]) -> list[str]:
    written = set(marker.get("files", [])) | {MARKER}
    extra = []
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder).as_posix()
        if p.is_dir() and not p.is_symlink():
            if not any(w.startswith(rel + "/") for w in written):
                extra.append(rel + "/")
            continue
        if rel not in written:
            extra.append(rel)
    return extra


def check_output(
    out: Path | str, policy: OutputPolicy | None = None, *, kind: str = "folder"
) -> Path:
    """Raise :class:`OutputRefused` unless ``out`` may be written under ``policy``.

    ``kind`` is ``"folder"`` (a marked output folder), or a single file: ``"file"``
    (any type), ``"png"`` or ``"gif"`` (an existing file must be of that type).
    """
    policy = policy or current_policy()
    opt = policy.option
    text = str(out)
    if text.strip() == "":
        raise OutputRefused("expected an output path, found an empty string", path=opt)
    out = Path(out)
    if out.name in ("", ".", "..") or text.rstrip("/") in ("", ".", ".."):
        raise OutputRefused(f"refusing to write to {text!r}: name a new folder instead", path=opt)
    resolved = out.resolve()
    if resolved == Path(resolved.anchor) or resolved in (Path.cwd(), Path.home()):
        raise OutputRefused(
            f"refusing to write to {text!r} ({resolved}): name a new folder", path=opt
        )
    for root in SYSTEM_ROOTS:
        if _is_within(resolved, Path(root)):
            raise OutputRefused(f"refusing to write under {root}: {text}", path=opt)
    if out.is_symlink():
        raise OutputRefused(
            f"{text} is a symbolic link (to {os.readlink(out)}); refusing to replace a link: "
            f"name the {'folder' if kind == 'folder' else 'file'} itself or a new path",
            path=opt,
        )
    # a new file may join a folder the toolkit wrote even when that folder is an input
    # (eval-predictor's plot beside the model it reads); nothing in an input is replaced
    parent_marker = read_marker(out.parent) if kind != "folder" else None
    joins_ours = parent_marker is not None and (
        not out.exists() or parent_marker.get("added", {}).get(out.name) == policy.command
    )
    for inp in () if joins_ours else policy.protected:
        inp = Path(inp).resolve()
        if _is_within(resolved, inp) or _is_within(inp, resolved):
            raise OutputRefused(
                f"refusing to write to {text}: it is or holds the input {inp}", path=opt
            )
    if kind != "folder":
        _check_file(out, policy, FILE_TYPES.get(kind))
    elif out.exists():
        _check_folder(out, policy)
    parent = resolved.parent
    while not parent.exists():
        parent = parent.parent
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputRefused(f"cannot write to {text}: {parent} is not writable", path=opt)
    return out


def _check_folder(out: Path, policy: OutputPolicy) -> None:
    """An existing ``out``: only an empty folder, or a marked one (same command or
    ``force``; files the toolkit did not write: ``force``)."""
    text, opt = str(out), policy.option
    if not out.is_dir():
        raise OutputRefused(f"{text} exists and is not a folder; refusing to replace it", path=opt)
    marker = read_marker(out)
    if marker is None:
        if any(out.iterdir()):
            raise OutputRefused(
                f"{text} exists and was not written by cdp_symbolic "
                f"(no {MARKER}); refusing to replace it",
                path=opt,
            )
        return
    writer = marker.get("command")
    if writer != policy.command and not policy.force:
        raise OutputRefused(
            f"{text} holds the output of {_who(writer)}, which {_who(policy.command)} "
            f"does not replace; pass --force to replace it, or choose another path",
            path=opt,
        )
    extra = _extra_files(out, marker)
    if extra and not policy.force:
        shown = ", ".join(extra[:3]) + (f" and {len(extra) - 3} more" if len(extra) > 3 else "")
        raise OutputRefused(
            f"{text} holds files cdp_symbolic did not write "
            f"({shown}); pass --force to replace the folder",
            path=opt,
        )


def _check_file(out: Path, policy: OutputPolicy, signature: bytes | None) -> None:
    """An existing single-file output: never another command's listed file nor a file
    of another type; an unlisted file of the right type only with ``force``."""
    text, opt = str(out), policy.option
    if out.is_dir():
        raise OutputRefused(f"{text} is a folder; expected a file path", path=opt)
    if not out.exists():
        return
    owner = _owner(out)
    if owner is not None and owner != policy.command:
        raise OutputRefused(
            f"{text} is part of the output of {_who(owner)} (listed in "
            f"{out.parent / MARKER}); {_who(policy.command)} never replaces it: "
            "choose another path",
            path=opt,
        )
    if signature is not None and _head(out, len(signature)) != signature:
        raise OutputRefused(
            f"{text} exists and is not a {_type_name(signature)} file; refusing to "
            "replace it with one (even with --force): choose another path",
            path=opt,
        )
    if owner is None and not policy.force:
        raise OutputRefused(
            f"{text} exists and was not written by cdp_symbolic; pass --force to replace it",
            path=opt,
        )


def _head(path: Path, n: int) -> bytes:
    try:
        with open(path, "rb") as fh:
            return fh.read(n)
    except OSError:
        return b""


def _type_name(signature: bytes) -> str:
    return next(k.upper() for k, v in FILE_TYPES.items() if v == signature)


def _signature_of(data: bytes) -> bytes | None:
    return next((v for v in FILE_TYPES.values() if data.startswith(v)), None)


def _owner(path: Path) -> str | None:
    """The command that wrote ``path`` into a marked folder (None: not listed)."""
    marker = read_marker(path.parent)
    if marker is None or path.name not in marker.get("files", []):
        return None
    owner = marker.get("added", {}).get(path.name, marker.get("command"))
    return owner if isinstance(owner, str) else ""


def _add_to_marker(path: Path, command: str) -> None:
    """A file written into a marked folder joins the marker's list (it is ours too),
    with its sha256 (updated when it is redrawn)."""
    marker = read_marker(path.parent)
    if marker is None:
        return
    if path.name not in marker.get("files", []):
        marker["files"] = sorted([*marker.get("files", []), path.name])
        marker["added"] = {**marker.get("added", {}), path.name: command}
    sums = marker.get("sha256")
    if isinstance(sums, dict):
        marker["sha256"] = {**sums, path.name: file_sha256(path)}
    write_file_atomic(path.parent / MARKER, dumps(marker), checked=True)


_TMP = re.compile(r"^\.(?P<name>.+)\.(?:tmp|old)-(?P<pid>\d+)-")


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale(parent: Path, name: str) -> list[Path]:
    """Remove ``.<name>.tmp-<pid>-*`` / ``.<name>.old-<pid>-*`` left by dead processes."""
    removed = []
    try:
        entries = list(Path(parent).iterdir())
    except OSError:
        return removed
    for p in entries:
        m = _TMP.match(p.name)
        if m and m["name"] == name and not _pid_alive(int(m["pid"])):
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
            else:
                p.unlink(missing_ok=True)
            removed.append(p)
    return removed


def _fix_modes(root: Path) -> None:
    """mkdtemp/mkstemp make 0700/0600: give the umask's modes, as ``cp`` would."""
    mask = _umask()
    dmode, fmode = 0o777 & ~mask, 0o666 & ~mask
    root.chmod(dmode)
    for p in root.rglob("*"):
        if not p.is_symlink():
            p.chmod(dmode if p.is_dir() else fmode)


def _marker(policy: OutputPolicy, root: Path, files: Iterable[str]) -> str:
    from cdp_symbolic import __version__

    names = sorted(files)
    return dumps(
        {
            "tool": TOOL,
            "version": __version__,
            "command": policy.command,
            "files": names,
            "sha256": {n: file_sha256(root / n) for n in names},
        }
    )


def _os_error(out: Path, err: OSError, policy: OutputPolicy) -> OutputRefused:
    return OutputRefused(f"cannot write to {out}: {err.strerror or err}", path=policy.option)


@contextlib.contextmanager
def staged_dir(out: Path | str, policy: OutputPolicy | None = None) -> Iterator[Path]:
    """Yield an empty temporary folder; on success it becomes ``out``, whole.

    The caller fills the folder (large files can be streamed into it). If the block
    raises, or the process dies, ``out`` is as it was before; a dead run's temporary
    is removed by the next run writing the same ``out``.
    """
    policy = policy or current_policy()
    out = check_output(out, policy)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        remove_stale(out.parent, out.name)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-{os.getpid()}-", dir=out.parent))
    except OSError as err:
        raise _os_error(out, err, policy) from err
    try:
        yield tmp
        written = [p.relative_to(tmp).as_posix() for p in sorted(tmp.rglob("*")) if p.is_file()]
        (tmp / MARKER).write_text(_marker(policy, tmp, written), encoding="utf-8")
        _fix_modes(tmp)
        check_output(out, policy)  # again: the world may have changed while we worked
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-{os.getpid()}-", dir=out.parent))
            os.replace(out, old / "x")
            os.replace(tmp, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out)
    except OSError as err:
        shutil.rmtree(tmp, ignore_errors=True)
        raise _os_error(out, err, policy) from err
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_dir_atomic(
    out: Path | str, files: dict[str, str | bytes], policy: OutputPolicy | None = None
) -> None:
    """Write ``files`` into ``out`` so that readers see the old or the new folder, whole."""
    with staged_dir(out, policy) as tmp:
        for name, data in files.items():
            path = tmp / name
            path.parent.mkdir(parents=True, exist_ok=True)
            if isinstance(data, str):
                path.write_text(data, encoding="utf-8")
            else:
                path.write_bytes(data)


def write_file_atomic(
    path: Path | str,
    data: str | bytes,
    policy: OutputPolicy | None = None,
    *,
    checked: bool = False,
) -> None:
    """Write one file through a temporary sibling and a rename.

    ``checked=False`` applies the output rule for a single file (never over another
    command's listed file nor a file of another type than ``data``; an unlisted file
    only with ``force``); inside a folder being staged, pass ``checked=True``.
    """
    policy = policy or current_policy()
    path = Path(path)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    if not checked:
        sig = _signature_of(raw)
        kind = next((k for k, v in FILE_TYPES.items() if v == sig), "file")
        check_output(path, policy, kind=kind)
        if path.exists() and _signature_of(_head(path, 8)) != _signature_of(raw):
            raise OutputRefused(
                f"{path} exists and is another type of file than the one being written; "
                "refusing to replace it (even with --force): choose another path",
                path=policy.option,
            )
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        remove_stale(path.parent, path.name)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.tmp-{os.getpid()}-", dir=path.parent)
    except OSError as err:
        raise _os_error(path, err, policy) from err
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
        if path.name != MARKER:
            _add_to_marker(path, policy.command)
    except OSError as err:
        Path(tmp).unlink(missing_ok=True)
        raise _os_error(path, err, policy) from err
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
