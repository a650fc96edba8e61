"""Resource bounds of the spec loader (issue 10): alias bombs and deep nesting.

Each case runs ``cdp-compile`` in a subprocess limited to 2 GB of address space and
60 s, and must end with exit 2 and one ``path:line:col: error:`` line: never a
MemoryError, a RecursionError, a traceback or a kill.
"""

from __future__ import annotations

import os
import re
import resource
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from cdp_symbolic.htn.yamlread import MAX_SPEC_BYTES, MAX_YAML_DEPTH, MAX_YAML_NODES

DATA = Path(__file__).parent / "data"
BAD = DATA / "bad" / "htn"
DOMAIN = DATA / "good" / "painted"  # small: the subprocess's time is the loader's
LIMIT = 2 * 1024**3
# heartbeat notices of slow stages (pddl/progress.py) are not errors; everything else is
_PROGRESS = re.compile(r"\.\.\.( \d+ s| done in \d+ s)?$")


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (LIMIT, LIMIT))


def _compile(spec: Path, out: Path) -> tuple[subprocess.CompletedProcess[str], float]:
    script = Path(sys.executable).parent / "cdp-compile"
    t0 = time.perf_counter()
    proc = subprocess.run(
        [str(script), str(DOMAIN), "--specs", str(spec), "--out", str(out), "--no-fd"],
        capture_output=True,
        text=True,
        timeout=60,
        preexec_fn=_limit_memory,
    )
    return proc, time.perf_counter() - t0


def _flow_lists(path: Path, depth: int) -> Path:
    path.write_text("goals: " + "[" * depth + "]" * depth + "\n")
    return path


def _wide_bomb(path: Path, levels: int) -> Path:
    """Anchors on a mapping key's value, aliases in sequence items and mapping values."""
    lines = ["a0: &a0 {k: [x, y]}"]
    lines += [
        f"a{i}: &a{i} {{p: *a{i - 1}, q: [*a{i - 1}, *a{i - 1}, *a{i - 1}]}}"
        for i in range(1, levels)
    ]
    lines += [
        "goals:",
        "  - name: G",
        f"    description: *a{levels - 1}",
        "    htn: {chain: ['(fetch seat)']}",
    ]
    path.write_text("\n".join(lines) + "\n")
    return path


CASES = {
    "alias_bomb": lambda tmp: BAD / "alias_bomb.yaml",
    "alias_bomb_nodes": lambda tmp: BAD / "alias_bomb_nodes.yaml",
    "alias_recursive": lambda tmp: BAD / "alias_recursive.yaml",
    "deep_chains": lambda tmp: BAD / "deep_chains.yaml",
    "nesting_101": lambda tmp: BAD / "nesting_101.yaml",
    "step_deep_parens": lambda tmp: BAD / "step_deep_parens.yaml",
    "lists_100000_deep": lambda tmp: _flow_lists(tmp / "lists.yaml", 100_000),
    "bomb_in_a_description": lambda tmp: _wide_bomb(tmp / "wide.yaml", 40),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bounded_under_2gb(case: str, tmp_path: Path) -> None:
    spec = CASES[case](tmp_path)
    proc, seconds = _compile(spec, tmp_path / "out")
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip() and not _PROGRESS.search(ln)]
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    head = lines[0].split(":")
    assert lines[0].startswith(f"{spec}:") and head[1].isdigit() and head[2].isdigit()
    assert ": error: " in lines[0]
    assert not (tmp_path / "out").exists()
    print(f"{case}: exit 2 in {seconds:.2f} s")


def test_limits_are_the_documented_ones() -> None:
    readme = (Path(__file__).resolve().parents[1] / "htn_specs" / "README.md").read_text()
    assert MAX_YAML_NODES == 100_000 and "100,000 YAML nodes" in readme
    assert MAX_YAML_DEPTH == 256 and f"at most **{MAX_YAML_DEPTH}** deep" in readme
    assert MAX_SPEC_BYTES == 1_000_000 and "at most\n  **1,000,000 bytes**" in readme


def test_just_under_the_node_limit_loads(tmp_path: Path) -> None:
    """The limit is a count, not a guess: a file just below it expands and loads."""
    from cdp_symbolic.htn import load_specs

    # k aliases of a 1000-node list: the file holds about 1000 + k * 1000 nodes
    items = ", ".join(f"'(s{i})'" for i in range(997))
    k = (MAX_YAML_NODES - 1200) // 998
    aliases = ", ".join(["*big"] * k)
    (tmp_path / "g.yaml").write_text(
        f"big: &big [{items}]\nmore: [{aliases}]\ngoals:\n  - name: G\n    htn: {{chain: *big}}\n"
    )
    goals = load_specs(tmp_path / "g.yaml")
    assert len(goals.goals[0].steps) == 997
    (tmp_path / "g.yaml").write_text(
        f"big: &big [{items}]\nmore: [{aliases}, *big, *big]\n"
        "goals:\n  - name: G\n    htn: {chain: *big}\n"
    )
    from cdp_symbolic.errors import CdpInputError

    with pytest.raises(CdpInputError, match="past 100000 nodes"):
        load_specs(tmp_path / "g.yaml")


# -- bounded reading of spec and study files (issue 20) ---------------------------------
#
# /dev/zero grew to 24 GB, a FIFO hung and /proc/self/environ gave a traceback: each is
# refused before it is read, by every command that reads specs or a study, in a
# subprocess limited to 2 GB and 60 s. "{p}" in the message is the path given.

FURNITURE = Path(__file__).resolve().parents[1] / "domains" / "furniture"


def _fifo(tmp: Path) -> Path:
    os.mkfifo(tmp / "pipe.yaml")
    return tmp / "pipe.yaml"


def _fifo_in_a_folder(tmp: Path) -> Path:
    (tmp / "specs").mkdir()
    (tmp / "specs" / "a.yaml").write_text("goals: []\n")
    os.mkfifo(tmp / "specs" / "b.yaml")
    return tmp / "specs"


def _link_to_zero(tmp: Path) -> Path:
    (tmp / "zero.yaml").symlink_to("/dev/zero")
    return tmp / "zero.yaml"


def _sparse(tmp: Path) -> Path:
    with open(tmp / "big.yaml", "wb") as fh:
        fh.truncate(MAX_SPEC_BYTES + 1)  # a sparse file: no disk used
    return tmp / "big.yaml"


UNREADABLE: dict[str, tuple[Callable[[Path], Path], str, str]] = {
    "dev_zero": (lambda t: Path("/dev/zero"), "{p}", "found a character device"),
    "link_to_dev_zero": (_link_to_zero, "{p}", "found a character device"),
    "fifo": (_fifo, "{p}", "found a named pipe (FIFO)"),
    "fifo_in_a_folder": (_fifo_in_a_folder, "{p}/b.yaml", "found a named pipe (FIFO)"),
    "proc_environ": (
        lambda t: Path("/proc/self/environ"),
        "{p}",
        "found a kernel pseudo-file under /proc",
    ),
    "too_large": (
        _sparse,
        "{p}",
        f"too large: expected at most {MAX_SPEC_BYTES:,} bytes, found {MAX_SPEC_BYTES + 1:,} bytes",
    ),
    "folder": (lambda t: t, "{p}", "found a folder"),
}


def _argv(command: str, path: Path, tmp: Path) -> list[str]:
    out = ["--out", str(tmp / "out")]
    if command == "sweep":
        return ["sweep", str(path), *out]
    if command == "compile":
        return ["compile", str(FURNITURE), "--specs", str(path), *out, "--no-fd"]
    return [command, str(FURNITURE), "--specs", str(path)]


# a study is one file: a folder of specs is only the spec loader's case
READERS = [
    (case, command)
    for case in sorted(UNREADABLE)
    for command in ("compile", "diagnose", "sweep")
    if not (command == "sweep" and case == "fifo_in_a_folder")
]


@pytest.mark.parametrize(("case", "command"), READERS)
def test_spec_and_study_files_are_read_bounded(case: str, command: str, tmp_path: Path) -> None:
    make, where, found = UNREADABLE[case]
    work = tmp_path / "w"
    work.mkdir()
    path = make(work)
    what = "study file" if command == "sweep" else "spec file"
    proc = subprocess.run(
        [sys.executable, "-m", "cdp_symbolic.cli", *_argv(command, path, tmp_path)],
        capture_output=True,
        text=True,
        timeout=60,
        preexec_fn=_limit_memory,
    )
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip() and not _PROGRESS.search(ln)]
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    if case == "folder" and command != "sweep":
        expected = f"{path}: error: expected one or more *.yaml spec files in this folder"
    elif "too large" in found:
        expected = f"{path}: error: {what} {found}"
    else:
        expected = f"{where.format(p=path)}: error: expected a regular {what}, {found}"
    assert lines == [expected], proc.stderr[-2000:]
    assert not (tmp_path / "out").exists()


def test_read_text_bounds_are_exact(tmp_path: Path) -> None:
    """A file of exactly ``limit`` bytes reads; one byte more is refused unread."""
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.textfile import read_bytes, read_text

    f = tmp_path / "f.yaml"
    f.write_bytes(b"a" * 10)
    assert read_bytes(f, limit=10, what="spec file") == b"a" * 10
    with pytest.raises(CdpInputError, match="expected at most 9 bytes, found 10 bytes"):
        read_bytes(f, limit=9, what="spec file")
    f.write_bytes(b"\xef\xbb\xbfgoals: []\n")  # a BOM is dropped, as for PDDL files
    assert read_text(f, limit=100, what="spec file") == "goals: []\n"
    f.write_bytes(b"goals:\n  - x\xff\n")
    with pytest.raises(CdpInputError) as info:
        read_text(f, limit=100, what="spec file")
    assert (info.value.line, info.value.col) == (2, 6) and "byte 0xff" in info.value.message
    with pytest.raises(CdpInputError, match="spec file not found"):
        read_text(tmp_path / "missing.yaml", limit=100, what="spec file")


def test_a_pseudo_file_that_reports_size_zero_is_still_bounded() -> None:
    """/proc files say size 0 and may be endless: refused by path, never read."""
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.textfile import read_bytes

    for path in ("/proc/self/environ", "/proc/self/pagemap", "/sys/kernel/mm/transparent_hugepage"):
        if Path(path).exists():
            with pytest.raises(CdpInputError, match="pseudo-file|a folder"):
                read_bytes(path, limit=100, what="spec file")


def test_a_hide_and_seek_strategy_file_is_read_bounded(tmp_path: Path) -> None:
    """The strategy reader refuses before it reads (so before the grid is needed)."""
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.scenarios.hide_seek.strategies import load_strategy_spec

    fifo = _fifo(tmp_path)
    for path, found in ((Path("/dev/zero"), "a character device"), (fifo, "a named pipe")):
        with pytest.raises(CdpInputError) as info:
            load_strategy_spec(path, None)  # type: ignore[arg-type]
        assert str(info.value).startswith(
            f"{path}: error: expected a regular strategy file, found {found}"
        )
    from cdp_symbolic.scenarios.hide_seek.mapfile import load_map

    with pytest.raises(CdpInputError, match="expected a regular map file, found a named pipe"):
        load_map(fifo)
