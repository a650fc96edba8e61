"""Issue 20's loose ends: bounded PDDL and artifact reads, the FD helper's cleanup,
grouped FD failures, expectimax waste, the learned-belief doc script."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cdp_symbolic.errors import CdpInputError

ROOT = Path(__file__).resolve().parent.parent


def _run(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, timeout=timeout, env=env
    )


# -- 1. PDDL files are read through textfile.read_text ----------------------------------


def _domain_copy(tmp_path: Path) -> Path:
    folder = tmp_path / "kitchen"
    shutil.copytree(ROOT / "domains" / "kitchen", folder)
    return folder


def test_pddl_from_proc_is_refused_as_a_pseudo_file() -> None:
    from cdp_symbolic.pddl.reader import read_pddl

    problem = ROOT / "domains" / "kitchen" / "problem.pddl"
    with pytest.raises(CdpInputError, match="kernel pseudo-file under /proc") as err:
        read_pddl("/proc/self/status", problem, parse_up=False)
    assert str(err.value.path) == "/proc/self/status"


def test_pddl_fifo_is_refused_without_hanging(tmp_path: Path) -> None:
    fifo = tmp_path / "domain.pddl"
    os.mkfifo(fifo)
    code = (
        "import sys; from cdp_symbolic.pddl.reader import read_pddl\n"
        "from cdp_symbolic.errors import CdpInputError\n"
        "try: read_pddl(sys.argv[1], sys.argv[2], parse_up=False)\n"
        "except CdpInputError as e: print(e)\n"
    )
    run = _run(
        "-c", code, str(fifo), str(ROOT / "domains" / "kitchen" / "problem.pddl"), timeout=30
    )
    assert "expected a regular PDDL file, found a named pipe (FIFO)" in run.stdout, run


def test_pddl_size_limit_comes_from_read_text(tmp_path: Path) -> None:
    from cdp_symbolic.pddl.reader import read_pddl

    folder = _domain_copy(tmp_path)
    size = (folder / "domain.pddl").stat().st_size
    with pytest.raises(CdpInputError, match=f"PDDL file too large: expected at most {size - 1:,}"):
        read_pddl(folder / "domain.pddl", folder / "problem.pddl", max_bytes=size - 1)


# -- 2. input_hash and read_marker read with a bound -----------------------------------

_NO_HANG = (
    "import sys; from pathlib import Path\n"
    "from cdp_symbolic.artifacts import input_hash, read_marker\n"
    "from cdp_symbolic.errors import CdpInputError\n"
    "print('marker', read_marker(Path(sys.argv[1])))\n"
    "try: input_hash([Path(sys.argv[2])], {})\n"
    "except CdpInputError as e: print(e)\n"
)


def test_fifo_marker_and_input_do_not_hang(tmp_path: Path) -> None:
    from cdp_symbolic.artifacts import MARKER

    out = tmp_path / "out"
    out.mkdir()
    os.mkfifo(out / MARKER)
    os.mkfifo(tmp_path / "domain.pddl")
    run = _run("-c", _NO_HANG, str(out), str(tmp_path / "domain.pddl"), timeout=30)
    assert run.returncode == 0, run.stderr
    marker_line, error = run.stdout.splitlines()
    assert marker_line == "marker None"
    assert error == (
        f"{tmp_path / 'domain.pddl'}: error: expected a regular input file, "
        "found a named pipe (FIFO)"
    )


def test_huge_input_is_refused_unhashed(tmp_path: Path) -> None:
    from cdp_symbolic.artifacts import MAX_INPUT_BYTES, input_hash
    from cdp_symbolic.htn.yamlread import MAX_SPEC_BYTES
    from cdp_symbolic.pddl.reader import MAX_PDDL_BYTES

    assert MAX_INPUT_BYTES >= max(MAX_PDDL_BYTES, MAX_SPEC_BYTES)  # readers refuse first
    huge = tmp_path / "domain.pddl"
    with open(huge, "wb") as fh:  # sparse, past the limit: refused by its size alone
        fh.truncate(MAX_INPUT_BYTES * 16)
    with pytest.raises(CdpInputError, match="input file too large: expected at most"):
        input_hash([huge], {})
    small = tmp_path / "problem.pddl"
    small.write_text("(define)")
    assert input_hash([small], {"a": 1}) == input_hash([small], {"a": 1})


def test_huge_marker_reads_as_none(tmp_path: Path) -> None:
    from cdp_symbolic.artifacts import MARKER, read_marker

    with open(tmp_path / MARKER, "wb") as fh:
        fh.truncate(128 << 20)
    assert read_marker(tmp_path) is None
    (tmp_path / MARKER).unlink()
    (tmp_path / MARKER).write_text('{"tool": "cdp_symbolic", "files": []}')
    assert read_marker(tmp_path) == {"tool": "cdp_symbolic", "files": []}


def test_check_build_with_a_fifo_input_says_why(tmp_path: Path) -> None:
    from cdp_symbolic.compiler.loaded import verify_input_hash

    os.mkfifo(tmp_path / "spec.yaml")
    manifest = {
        "format": __import__("cdp_symbolic.compiler.loaded", fromlist=["FORMAT"]).FORMAT,
        "toolkit_version": __import__("cdp_symbolic").__version__,
        "options": {},
        "input_hash": "0" * 64,
    }
    why = verify_input_hash(manifest, [tmp_path / "spec.yaml"])
    assert why is not None and "cannot be checked" in why and "named pipe" in why


# -- 6. docs/learned-belief.md's cross.py reads today's paired keys ---------------------


def _doc_script(doc: Path, summary: str) -> str:
    text = doc.read_text(encoding="utf-8")
    start = text.index("```python\n", text.index(summary)) + len("```python\n")
    return text[start : text.index("```", start)]


def test_learned_belief_cross_script_runs(tmp_path: Path) -> None:
    script = tmp_path / "cross.py"
    script.write_text(_doc_script(ROOT / "docs" / "learned-belief.md", "cross.py (joint"))
    out = tmp_path / "eval"
    cli = ("-m", "cdp_symbolic.cli", "eval", str(ROOT / "domains" / "kitchen"))
    run = _run(
        *cli,
        "--methods",
        "cdp,passive",
        "--trials",
        "1",
        "--seed",
        "0",
        "--out",
        str(out),
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    episodes = str(out / "episodes.jsonl")
    run = _run(str(script), episodes, episodes)
    assert run.returncode == 0, run.stderr
    rows = [ln for ln in run.stdout.splitlines() if ln.startswith("| cdp |")]
    assert len(rows) == 1 and "+0.00 [+0.00, +0.00] p=1" in rows[0], run.stdout


# -- 4. FD failures are grouped like the other compile checks ---------------------------


def _fd_domain():
    from types import SimpleNamespace

    from cdp_symbolic.errors import Location
    from cdp_symbolic.htn.model import Goal, GoalSet, Node, NodeKind

    cond_at = Location("specs/g.yaml", 4, 16)
    lit = ((True, "(cooked pan)"),)
    htn = Node(NodeKind.STEP, step="s")
    goals = [
        Goal("base", htn, lit, Location("specs/g.yaml", 2, 3), (cond_at,)),
        Goal("base-a", htn, lit, Location("specs/g.yaml", 7, 3), (cond_at,)),
        Goal("base-b", htn, lit, Location("specs/g.yaml", 9, 3), (cond_at,)),
        Goal("other", htn, ((True, "(x)"),), Location("specs/g.yaml", 11, 3)),
        Goal("fine", htn, lit, Location("specs/g.yaml", 13, 3), (cond_at,)),
    ]
    return SimpleNamespace(goals=GoalSet(tuple(goals)))


def test_fd_failures_share_one_line_per_condition() -> None:
    from cdp_symbolic.compiler.compile import _refuse_fd_failures

    dom = _fd_domain()
    fd = {"base": (False, None), "base-a": (False, None), "other": (False, None)}
    fd |= {"base-b": (False, None), "fine": (True, 3)}
    with pytest.raises(CdpInputError) as err:
        _refuse_fd_failures(dom, fd)  # type: ignore[arg-type]
    assert str(err.value).splitlines() == [
        "specs/g.yaml:4:16: error: goals 'base', 'base-a', 'base-b': Fast Downward found "
        "no plan for their condition",
        "specs/g.yaml:11:3: error: goal 'other': Fast Downward found no plan for its condition",
    ]
    _refuse_fd_failures(dom, {"fine": (True, 3)})  # type: ignore[arg-type]


# -- 5. expectimax's waste counts a ruled-out choice step as extra ----------------------


def test_expectimax_waste_of_a_ruled_out_choice_step() -> None:
    from types import SimpleNamespace

    import numpy as np

    from cdp_symbolic.htn.model import Goal, GoalSet, chain, choice
    from cdp_symbolic.planning.expectimax import ExpectConfig, Expectimax
    from cdp_symbolic.policies import build_bank

    net = chain("(get)", choice(chain("(fetch a)", "(use a)"), chain("(fetch b)", "(use b)")))
    bank = build_bank(GoalSet((Goal("g", net), Goal("h", chain("(get)", "(fetch b)")))))
    ix = bank.vocab.index
    search = Expectimax(SimpleNamespace(bank=bank), ExpectConfig())  # type: ignore[arg-type]
    belief = np.array([0.75, 0.25])
    after_a = bank.vocab.mask(["(get)", "(fetch a)"])  # the human chose g's a branch
    assert search.waste(ix["(fetch b)"], after_a, belief) == pytest.approx(0.75)  # h only
    assert search.waste(ix["(use a)"], after_a, belief) == pytest.approx(0.25)
    assert search.waste(ix["(use b)"], after_a, belief) == pytest.approx(1.0)
    opened = bank.vocab.mask(["(get)"])  # both of g's branches still open
    assert search.waste(ix["(fetch b)"], opened, belief) == pytest.approx(0.0)
    assert search.waste(ix["(fetch b)"], after_a, belief) == pytest.approx(0.75)  # cached


# -- 3. a SIGTERM anywhere in _fd_run leaves no helper and no temp folder ---------------


def _tiny_problem():
    from unified_planning.shortcuts import (
        BoolType,
        Fluent,
        InstantaneousAction,
        Object,
        Problem,
        UserType,
    )

    item = UserType("Item")
    stored, at = Fluent("stored", BoolType(), i=item), Fluent("at", BoolType(), i=item)
    fetch = InstantaneousAction("fetch", i=item)
    fetch.add_precondition(stored(fetch.parameter("i")))
    fetch.add_effect(at(fetch.parameter("i")), True)
    p = Problem("tiny")
    p.add_fluent(stored, default_initial_value=False)
    p.add_fluent(at, default_initial_value=False)
    p.add_action(fetch)
    box = Object("box", item)
    p.add_object(box)
    p.set_initial_value(stored(box), True)
    return p


class _Signal(SystemExit):
    """What the worker's SIGTERM handler raises (worker._exit), at a chosen line."""


def test_sigterm_at_any_line_of_fd_run_leaves_nothing(tmp_path, monkeypatch) -> None:
    """The worker's signal handler raises at a bytecode boundary; each line of _fd_run,
    _temp_folder and the helper's start (up to its first goal) is tried in turn."""
    import contextlib
    import tempfile

    from cdp_symbolic.compiler import reachability as R

    problem, conds = _tiny_problem(), {"reach": ((True, "(at box)"),)}
    started: list[subprocess.Popen] = []
    real = subprocess.Popen

    class Tracked(real):  # type: ignore[misc, valid-type]
        def __init__(self, *args, **kw) -> None:
            super().__init__(*args, **kw)
            started.append(self)

    monkeypatch.setattr(R.subprocess, "Popen", Tracked)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    watched = {"_fd_run", "_temp_folder", "__init__", "start", "remove"}
    here = R.__file__
    k, reached_end = 0, False
    while not reached_end:
        k += 1
        seen = [0]

        def trace(frame, event, arg, k=k, seen=seen):
            if frame.f_code.co_filename != here:
                return None
            if event == "line" and frame.f_code.co_name in watched:
                seen[0] += 1
                if seen[0] == k:
                    sys.settrace(None)
                    raise _Signal(143)
            if event == "call" and frame.f_code.co_name == "run":  # first goal: inside
                sys.settrace(None)
            return trace

        cleanup = contextlib.ExitStack()
        try:
            sys.settrace(trace)
            try:
                R._fd_run(problem, conds, fork=True, cleanup=cleanup)
                reached_end = True
            except _Signal:
                pass
            finally:
                sys.settrace(None)
        finally:
            cleanup.close()  # serve() closes it on every way out
        alive = [p for p in started if p.poll() is None]
        for p in alive:  # a leak: end it (our own child) before failing
            p.kill()
            p.wait()
        assert not alive, f"helper left running by a signal at traced line {k}"
        assert list(tmp_path.iterdir()) == [], f"temp folder left by a signal at line {k}"
        started.clear()
        assert k < 200
    assert k > 5  # the signal was tried at several lines before the first goal ran
