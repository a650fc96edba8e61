"""Bounded resources (issue 10): big or deep PDDL ends in success or one clean error.

Every case runs ``cdp ground`` in a subprocess limited to a 2 GB address space and 60 s:
it must exit 0, or exit 2 with one ``path[:line:col]: error:`` line on stderr (besides
progress lines) and no traceback -- never a MemoryError, a kill or a timeout.
"""

from __future__ import annotations

import logging
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cdp_symbolic.grounding.ground import DEFAULT_MAX_GROUND_ACTIONS
from cdp_symbolic.pddl.progress import PROGRESS_LOGGER, heartbeat
from cdp_symbolic.pddl.reader import MAX_PDDL_BYTES
from cdp_symbolic.pddl.sexpr import MAX_DEPTH

LIMIT_BYTES = 2 * 1024**3
TIMEOUT = 60

TERNARY_DOMAIN = """(define (domain ternary)
  (:requirements :strips :typing)
  (:types agent thing - object)
  (:predicates (rel ?x - thing ?y - thing ?z - thing) (link ?x - thing ?y - thing ?z - thing)
               (mark ?x - thing) (free ?a - agent))
  (:action connect
    :parameters (?x - thing ?y - thing ?z - thing ?a - agent)
    :precondition (and (rel ?x ?y ?z) (free ?a))
    :effect (and (link ?x ?y ?z) (mark ?z)))
  (:action tag
    :parameters (?x - thing ?a - agent)
    :precondition (and (mark ?x) (free ?a))
    :effect (link ?x ?x ?x)))
"""

# every parameter free: n^3 ground actions for n things
WIDE_DOMAIN = """(define (domain wide)
  (:requirements :strips :typing)
  (:types agent thing - object)
  (:predicates (rel ?x - thing ?y - thing ?z - thing) (mark ?x - thing))
  (:action spread
    :parameters (?x - thing ?y - thing ?z - thing ?a - agent)
    :precondition (mark ?x)
    :effect (and (rel ?x ?y ?z) (mark ?y))))
"""


def _problem(domain: str, n: int, init: str, goal: str) -> str:
    things = " ".join(f"o{i}" for i in range(n))
    return (
        f"(define (problem {domain}-{n})\n  (:domain {domain})\n"
        f"  (:objects {things} - thing robot - agent)\n"
        f"  (:init {init})\n  (:goal {goal}))\n"
    )


def _folder(tmp_path: Path, name: str, domain: str, problem: str) -> Path:
    folder = tmp_path / name
    folder.mkdir()
    (folder / "domain.pddl").write_text(domain)
    (folder / "problem.pddl").write_text(problem)
    return folder


def _ternary(tmp_path: Path, n: int) -> Path:
    rel = " ".join(f"(rel o{i} o{(i + 1) % n} o{(i + 2) % n})" for i in range(n))
    return _folder(
        tmp_path,
        f"ternary{n}",
        TERNARY_DOMAIN,
        _problem("ternary", n, f"(free robot) {rel}", "(link o0 o1 o2)"),
    )


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (LIMIT_BYTES, LIMIT_BYTES))


def _cdp(*args: str | Path) -> subprocess.CompletedProcess[str]:
    """``cdp ARGS`` under the 2 GB / 60 s bounds; asserts the outcome is clean: exit 0, or
    exit 2 with one error line."""
    cmd = [sys.executable, "-m", "cdp_symbolic.cli", *map(str, args)]
    run = subprocess.run(
        cmd, capture_output=True, text=True, timeout=TIMEOUT, preexec_fn=_limit_memory
    )
    assert run.returncode in (0, 2), (run.returncode, run.stderr[-2000:])
    assert "Traceback" not in run.stderr and "MemoryError" not in run.stderr, run.stderr[-2000:]
    if run.returncode == 2:
        assert len(_errors(run)) == 1, run.stderr
    return run


def _errors(run: subprocess.CompletedProcess[str]) -> list[str]:
    """stderr without the progress lines."""
    return [ln for ln in run.stderr.splitlines() if not ln.startswith(PROGRESS_LOGGER)]


def test_ternary_predicate_60_objects_grounds(tmp_path: Path) -> None:
    run = _cdp("ground", _ternary(tmp_path, 60), "--json")
    assert run.returncode == 0
    assert '"ground_actions": 120' in run.stdout  # 60 connect + 60 tag


def test_ternary_predicate_300_objects_grounds(tmp_path: Path) -> None:
    # 300^3 possible rel atoms; only the 300 in :init are ever built
    run = _cdp("ground", _ternary(tmp_path, 300), "--json")
    assert run.returncode == 0
    assert '"ground_actions": 600' in run.stdout


def test_estimate_over_the_default_limit_is_refused(tmp_path: Path) -> None:
    folder = _folder(tmp_path, "wide", WIDE_DOMAIN, _problem("wide", 300, "(mark o0)", "(mark o1)"))
    run = _cdp("ground", folder)
    assert run.returncode == 2
    (line,) = _errors(run)
    assert line.startswith(f"{folder / 'domain.pddl'}: error: ")
    assert "up to 27,000,000 ground actions" in line and "action spread" in line
    assert f"over the limit of {DEFAULT_MAX_GROUND_ACTIONS:,}" in line
    assert "--max-ground-actions 30000000" in line


def test_max_ground_actions_lowers_and_raises_the_limit(tmp_path: Path) -> None:
    folder = _folder(tmp_path, "wide", WIDE_DOMAIN, _problem("wide", 20, "(mark o0)", "(mark o1)"))
    low = _cdp("ground", folder, "--max-ground-actions", "7999")
    assert low.returncode == 2
    assert "up to 8,000 ground actions" in low.stderr and "over the limit of 7,999" in low.stderr
    high = _cdp("ground", folder, "--max-ground-actions", "8000", "--json")
    assert high.returncode == 0 and '"ground_actions": 8000' in high.stdout
    bad = _cdp("ground", folder, "--max-ground-actions", "0")  # the argument table's rule
    assert bad.returncode == 2 and "--max-ground-actions" in _errors(bad)[0]
    assert "expected an integer in [1, " in _errors(bad)[0]


def _nested(depth: int) -> str:
    pre = "(mark ?x)"
    for _ in range(depth):
        pre = f"(and {pre})"
    return WIDE_DOMAIN.replace(":precondition (mark ?x)", f":precondition {pre}")


def test_thousand_nested_ands_give_a_located_error(tmp_path: Path) -> None:
    folder = _folder(tmp_path, "deep", _nested(1000), _problem("wide", 2, "(mark o0)", "(mark o1)"))
    run = _cdp("ground", folder)
    assert run.returncode == 2
    (line,) = _errors(run)
    # (define, (:action, :precondition's 30 (and ...: the 33rd list is one too many
    assert line.startswith(f"{folder / 'domain.pddl'}:7:")
    assert f"nested more than {MAX_DEPTH} levels deep" in line


def test_nesting_up_to_the_limit_works(tmp_path: Path) -> None:
    # (define (:action (and x (MAX_DEPTH - 3)) (mark ?x)): MAX_DEPTH lists deep
    folder = _folder(
        tmp_path, "deep", _nested(MAX_DEPTH - 3), _problem("wide", 2, "(mark o0)", "(mark o1)")
    )
    run = _cdp("ground", folder, "--json")
    assert run.returncode == 0 and '"ground_actions": 8' in run.stdout


def test_large_problem_file_is_refused_unparsed(tmp_path: Path) -> None:
    n = MAX_PDDL_BYTES // 20 + 1
    init = "\n".join(f"(mark o{i})" for i in range(n))
    folder = _folder(tmp_path, "big", WIDE_DOMAIN, _problem("wide", n, init, "(mark o1)"))
    size = (folder / "problem.pddl").stat().st_size
    assert size > MAX_PDDL_BYTES
    start = time.perf_counter()
    run = _cdp("ground", folder)
    assert run.returncode == 2 and time.perf_counter() - start < 20
    (line,) = _errors(run)
    assert line.startswith(f"{folder / 'problem.pddl'}: error: PDDL file too large")


def test_slow_parse_reports_progress(tmp_path: Path) -> None:
    """A problem that unified-planning needs several seconds for says so on stderr."""
    run = _cdp("ground", _ternary(tmp_path, 3000), "--json")  # 80 kB: 2-5 s in UP's grammar
    assert run.returncode == 0 and '"ground_actions": 6000' in run.stdout
    notes = [ln for ln in run.stderr.splitlines() if ln.startswith(PROGRESS_LOGGER)]
    if notes:  # a quick machine parses it in under 2 s, and then nothing is said
        assert "parsing ternary3000/problem.pddl (" in notes[0], notes
        assert "kB) with unified-planning ..." in notes[0], notes


def test_heartbeat_is_silent_when_quick_and_speaks_when_slow(
    caplog: pytest.LogCaptureFixture,
) -> None:
    with caplog.at_level(logging.INFO, logger=PROGRESS_LOGGER):
        with heartbeat("quick", after=0.5):
            pass
        assert caplog.messages == []
        with heartbeat("slow stage", after=0.05, every=0.1):
            time.sleep(0.3)
    assert caplog.messages[0] == "slow stage ..."
    assert caplog.messages[-1].startswith("slow stage ... done in ")
    assert len(caplog.messages) >= 3


@pytest.mark.parametrize(
    "argv",
    [
        ["compile", "domains/furniture", "--no-fd"],
        ["compile", "domains/hide_and_seek/small-dense-room"],
        ["eval", "domains/hide_and_seek/small-dense-room", "--episodes", "1"],
        ["diagnose", "domains/furniture"],
        ["play", "domains/furniture"],
    ],
)
def test_every_domain_command_honours_max_ground_actions(tmp_path: Path, capsys, argv) -> None:
    from cdp_symbolic.cli import _run

    root = Path(__file__).resolve().parent.parent
    argv = [argv[0], str(root / argv[1]), *argv[2:], "--max-ground-actions", "5"]
    if argv[0] in ("compile", "eval"):
        argv += ["--out", str(tmp_path / "out")]
    assert _run(argv, None) == 2
    err = capsys.readouterr().err
    assert "over the limit of 5" in err and not (tmp_path / "out").exists()
