"""Is a domain's compile still good? The check behind :func:`~.pipeline.load`'s fast path.

``cdp-compile`` ran unified-planning's reader and every check over exactly the files
whose sha256 it recorded as ``input_hash`` in ``build/<name>/manifest.json``. While
those files are unchanged, a load needs only our own reader (outlines, then
:func:`~cdp_symbolic.grounding.lifted.lift_outline`): unified-planning's reading would
say nothing new, and its import and parse cost 2-6 s. Anything else -- no build, a
build from other files, other options, another toolkit version, an edited or
unreadable manifest -- is not trusted, and :class:`BuildStatus` says why.

Nothing here imports unified-planning or reads an artifact beyond the manifest.
"""

from __future__ import annotations

import json
import os
import stat
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cdp_symbolic.artifacts import MARKER, TOOL, input_hash
from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.layout import build_dir

MANIFEST = "manifest.json"
# compiler.compile.FORMAT, repeated so that a check does not import the compile's
# workers; tests/test_fast_load.py holds the two equal. Were they ever to differ, a
# build would only be called stale (never trusted wrongly): the format is hashed.
FORMAT = 1
# the kitchen's manifest is 37 kB; a larger one is not a manifest this toolkit wrote
MAX_MANIFEST_BYTES = 8_000_000
MAX_MARKER_BYTES = 1_000_000  # a list of file names


@dataclass(frozen=True, slots=True)
class BuildStatus:
    """A build folder's verdict for a given set of input files."""

    build: Path
    fresh: bool
    reason: str = ""  # why it cannot be used ("" when fresh)

    def notice(self) -> str:
        """One line for the log: what is used instead, and why."""
        return f"{_shown(self.build)} {self.reason}: parsing with unified-planning"


def input_files(domain_path: Path, problem_path: Path, spec_files: Sequence[Path]) -> list[Path]:
    """The files a compile hashes: the domain, its (first) problem, every spec file."""
    return [Path(domain_path), Path(problem_path), *map(Path, spec_files)]


def check_build(
    domain_dir: Path | str, files: Sequence[Path], build: Path | str | None
) -> BuildStatus:
    """Whether ``build`` (default: ``build/<name>`` beside ``domains/``) holds a compile of
    exactly ``files`` by this toolkit version; never raises."""
    folder = Path(build) if build is not None else build_dir(domain_dir)
    if not (folder / MANIFEST).exists():
        return BuildStatus(
            folder, False, f"has no {MANIFEST} (not compiled; cdp-compile makes loads fast)"
        )
    marker = read_json(folder / MARKER, MAX_MARKER_BYTES)
    if (
        isinstance(marker, str)
        or marker.get("tool") != TOOL
        or not isinstance(marker.get("files"), list)
        or MANIFEST not in marker["files"]
    ):
        return BuildStatus(folder, False, f"has no {MARKER} listing {MANIFEST}: not a compile's")
    manifest = read_json(folder / MANIFEST, MAX_MANIFEST_BYTES)
    if isinstance(manifest, str):
        return BuildStatus(folder, False, manifest)
    why = verify_input_hash(manifest, files)
    return BuildStatus(folder, why is None, why or "")


def read_json(path: Path, limit: int) -> dict[str, Any] | str:
    """The JSON object in ``path``, or why it cannot be read: it must be a regular file
    (a FIFO or a device is never opened for a blocking read) of at most ``limit`` bytes
    holding one JSON object. (The marker's per-file sha256, once it records them, is
    checked beside this.)"""
    name = path.name
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as err:
        return f"has an unreadable {name} ({err.strerror})"
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            return f"has a {name} that is not a regular file"
        if info.st_size > limit:
            return f"has a {name} over {limit:,} bytes"
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(limit + 1)
    except OSError as err:
        return f"has an unreadable {name} ({err.strerror})"
    finally:
        os.close(fd)
    if len(data) > limit:
        return f"has a {name} over {limit:,} bytes"
    try:
        obj = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError):
        return f"has a {name} that is not valid JSON (edited or cut short?)"
    return obj if isinstance(obj, dict) else f"has a {name} that is not an object"


def verify_input_hash(manifest: dict[str, Any], files: Sequence[Path]) -> str | None:
    """None when ``manifest`` records exactly these files' input hash (as
    :func:`cdp_symbolic.compiler.compile._input_hash` makes it: the files' names and
    bytes, the compile's options, the toolkit version and the format), else why not."""
    from cdp_symbolic import __version__

    if manifest.get("kind") is not None:  # a hide-and-seek map's compile (another pipeline)
        return f"holds a {manifest.get('kind')!s:.40} compile, not a cooking domain's"
    if manifest.get("format") != FORMAT:
        return f"has manifest format {manifest.get('format')!r}, expected {FORMAT}"
    if manifest.get("toolkit_version") != __version__:
        return f"was compiled by toolkit {manifest.get('toolkit_version')!r}, this is {__version__}"
    options, recorded = manifest.get("options"), manifest.get("input_hash")
    if not isinstance(options, dict) or not isinstance(recorded, str):
        return f"has a {MANIFEST} without its options and input_hash"
    try:
        digest = input_hash(files, {**options, "toolkit": __version__, "format": FORMAT})
    except (OSError, CdpInputError, TypeError, ValueError) as err:  # an input vanished or
        # is no longer a bounded regular file; odd options
        return f"cannot be checked ({err})"
    if digest != recorded:
        return (
            "is stale (the domain, problem or spec files are not those it was compiled "
            "from; cdp-compile again)"
        )
    return None


def _shown(path: Path) -> str:
    """``build/kitchen`` when under the current folder, else the absolute path."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except (OSError, ValueError):
        return str(path)
