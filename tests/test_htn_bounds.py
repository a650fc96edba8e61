"""Resource bounds of the spec loader (issue 10): alias bombs and deep nesting.

Each case runs ``cdp-compile`` in a subprocess limited to 2 GB of address space and
60 s, and must end with exit 2 and one ``path:line:col: error:`` line: never a
MemoryError, a RecursionError, a traceback or a kill.
"""

from __future__ import annotations

import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cdp_symbolic.htn.yamlread import MAX_YAML_DEPTH, MAX_YAML_NODES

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
