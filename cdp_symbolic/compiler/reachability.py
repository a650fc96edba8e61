"""Independent confirmation by Fast Downward (lama-first) that each goal condition is
reachable from the problem's initial state.

:func:`fd_reachable` writes the PDDL with unified-planning's PDDLWriter once per kind
of goal, substitutes each goal into the ``(:goal (and ...))`` block in the writer's
format, and hands the files to ONE helper Python process. The helper imports FD's
translator once and, per goal, forks a child that runs it (pristine module state, as
a fresh ``python -m fast_downward.translate``), then the ``downward`` search binary
with the driver's ``ALIASES["lama-first"]``; without ``os.fork``, a fresh translator
process per goal. Same text, components and exit codes as unified-planning's
``OneshotPlanner(name="fast-downward")``, kept as the reference ``fd_reachable_up`` in
``tests/test_reachability.py``.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from cdp_symbolic.errors import CdpError

Progress = Callable[[int, int], None] | None  # (goals done, goals to run)

# FD's exit codes (driver/returncodes.py) as unified-planning reads the driver's: the
# search's code with a plan file is SOLVED_SATISFICING; these mean UNSOLVABLE; anything
# else is a failure (UP's INTERNAL_ERROR, MEMOUT, ...), which raises CdpError here.
_PLAN_FOUND = (0, 1, 2, 3)
_UNSOLVABLE = (10, 11, 12, 13)
_TRANSLATE_CRITICAL_ERROR = 30  # the driver's code for a translator exiting with 1
_DRIVER_CRITICAL_ERROR = 35
_GOAL_OPEN = " (:goal (and \n"  # PDDLWriter._write_problem's goal block
_GOAL_SEP = "\n           "
_GOAL_CLOSE = "\n        )\n )\n"
_PLAN_SKIP = re.compile(r"^\s*(;.*)?$")  # PDDLReader.parse_plan_string skips these lines


def _goal_expr(problem: Any, condition: Sequence[tuple[bool, str]]) -> Any:
    from unified_planning.shortcuts import And, Not

    lits = []
    for positive, atom in condition:
        name, *args = atom[1:-1].split()
        exp = problem.fluent(name)(*(problem.object(a) for a in args))
        lits.append(exp if positive else Not(exp))
    return And(lits) if lits else True


def _goal_problem(problem: Any, condition: Sequence[tuple[bool, str]]) -> Any:
    q = problem.clone()
    q.clear_goals()
    q.add_goal(_goal_expr(q, condition))
    return q


class _Texts:
    """The PDDL texts unified-planning writes for ``_goal_problem(problem, cond)``.

    The domain's ``:requirements`` follow the goal (a negative literal adds
    ``:negative-preconditions``), so each kind of goal gets the writer of its first
    goal problem; the others only change the ``(:goal (and ...))`` block, whose lines
    come from the same simplify and converter the writer uses, with its names.
    """

    def __init__(self, problem: Any) -> None:
        self.problem = problem
        self.bases: dict[bool, tuple[str, str, str, Any]] = {}

    def texts(self, cond: Sequence[tuple[bool, str]]) -> tuple[str, str]:
        """(domain, problem) text of ``cond``'s goal problem."""
        kind = any(not positive for positive, _ in cond)
        if kind not in self.bases:
            from unified_planning.io import PDDLWriter
            from unified_planning.io.pddl_writer import ConverterToPDDLString

            writer = PDDLWriter(_goal_problem(self.problem, cond))  # as PDDLPlanner does
            domain, text = writer.get_domain(), writer.get_problem()
            start = text.find(_GOAL_OPEN)
            end = text.find(_GOAL_CLOSE, start)
            if start < 0 or end < 0 or text.count(_GOAL_OPEN) != 1:
                raise CdpError("unexpected PDDLWriter output: no single (:goal (and ...)) block")
            conv = ConverterToPDDLString(self.problem.environment, writer.get_pddl_name)
            self.bases[kind] = (domain, text[:start], text[end + len(_GOAL_CLOSE) :], conv)
        domain, head, tail, conv = self.bases[kind]
        goal = _goal_expr(self.problem, cond)
        lines: list[str] = []
        if goal is not True and not goal.is_true():  # Problem.add_goal drops TRUE
            g = goal.simplify()
            lines = [conv.convert(a) for a in g.args] if g.is_and() else [conv.convert(g)]
        return domain, f"{head}{_GOAL_OPEN}           {_GOAL_SEP.join(lines)}{_GOAL_CLOSE}{tail}"


def fd_reachable(
    problem: Any,
    conditions: dict[str, Sequence[tuple[bool, str]]],
    progress: Progress = None,
    cleanup: contextlib.ExitStack | None = None,
) -> dict[str, tuple[bool, int | None]]:
    """{goal: (solved?, plan length)} for every non-empty condition, via Fast Downward.

    Identical to UP's OneshotPlanner per goal (``fd_reachable_up`` in the tests), in
    one helper process. unified-planning only
    writes the PDDL, in the calling thread (its expression manager is not thread-safe);
    FD runs in the helper, so a caller may run this whole function in a background
    thread. An FD failure other than "unsolvable" raises CdpError.

    ``cleanup`` (a worker handler's, :func:`cdp_symbolic.compiler.worker.serve`) gets
    the helper's kill and the temp folder's removal before either exists, so a SIGTERM
    anywhere in here leaves neither behind; without it they are undone on return.
    """
    return _fd_run(
        problem, conditions, fork=hasattr(os, "fork"), progress=progress, cleanup=cleanup
    )


def _fd_run(
    problem: Any,
    conditions: dict[str, Sequence[tuple[bool, str]]],
    fork: bool,
    progress: Progress = None,
    cleanup: contextlib.ExitStack | None = None,
) -> dict[str, tuple[bool, int | None]]:
    todo = {name: cond for name, cond in conditions.items() if cond}
    out: dict[str, tuple[bool, int | None]] = {}
    if not todo:
        return out
    texts = _Texts(problem)
    undo = contextlib.ExitStack()  # holds nothing yet: a signal here leaks nothing
    if cleanup is not None:
        cleanup.callback(undo.close)  # idempotent: a normal return has closed it already
    with undo:
        tmp = _temp_folder(undo)  # its removal is registered before it is made
        helper = _Helper(tmp, fork)
        undo.callback(helper.kill)  # before the process exists
        helper.start()  # starts while the PDDL is written
        files: dict[str, Path] = {}  # domain text -> its file
        for name, cond in todo.items():
            domain, text = texts.texts(cond)
            if domain not in files:
                files[domain] = tmp / f"domain{len(files)}.pddl"
                files[domain].write_text(domain)
            (tmp / "problem.pddl").write_text(text)
            reply = helper.run(str(files[domain]), str(tmp / "problem.pddl"))
            out[name] = _outcome(name, reply)
            if progress is not None:
                progress(len(out), len(todo))
        helper.close()
    return out


def _temp_folder(undo: contextlib.ExitStack) -> Path:
    """A new private ``cdp-fd-*`` folder in the temp dir, its removal on ``undo`` first.

    The name is chosen and its removal registered before ``mkdir`` (unlike ``mkdtemp``,
    which returns the folder made: a signal before the caller registers it leaks it).
    A name that exists already is someone else's: it is dropped, never removed.
    """
    held: list[Path] = []

    def remove() -> None:
        for path in held:
            shutil.rmtree(path, ignore_errors=True)

    undo.callback(remove)
    base = Path(tempfile.gettempdir())
    while True:
        held[:] = [base / f"cdp-fd-{secrets.token_hex(8)}"]
        try:
            held[0].mkdir(mode=0o700)
        except FileExistsError:
            held.clear()
            continue
        return held[0]


def _outcome(name: str, reply: dict[str, Any]) -> tuple[bool, int | None]:
    code, length, stage = reply["code"], reply["length"], reply["stage"]
    if stage == "search" and code in _PLAN_FOUND:  # the driver's exit code: search's
        return length is not None, length
    if stage != "helper" and code in _UNSOLVABLE:
        return False, length
    raise CdpError(
        f"Fast Downward failed on goal {name!r}: {reply['stage']} exit code {code}: "
        f"{reply['last'] or '(no output)'}"
    )


class _Helper:
    """The main side of the helper process: one JSON line per goal each way."""

    def __init__(self, tmp: Path, fork: bool) -> None:
        self.tmp, self.fork = tmp, fork
        self.err = tmp / "helper.err"
        self.proc: subprocess.Popen[str] | None = None  # start() runs it

    def start(self) -> None:
        fd_root = _fd_root()
        tmp = self.tmp
        (tmp / "work").mkdir()
        pkg_root = str(Path(__file__).resolve().parents[2])
        boot = (
            "import sys; sys.path.append(sys.argv[1]); "
            "from cdp_symbolic.compiler.reachability import _helper_main; "
            "_helper_main(*sys.argv[2:])"
        )
        cmd = [sys.executable, "-c", boot, pkg_root, str(fd_root), str(tmp / "work")]
        with open(self.err, "w") as err:
            self.proc = subprocess.Popen(
                [*cmd, "fork" if self.fork else "spawn"],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=err,
                cwd=tmp,
                text=True,
                start_new_session=os.name == "posix",  # kill() reaches its children
            )

    def run(self, domain: str, problem: str) -> dict[str, Any]:
        assert (
            self.proc is not None and self.proc.stdin is not None and self.proc.stdout is not None
        )
        try:
            self.proc.stdin.write(json.dumps({"domain": domain, "problem": problem}) + "\n")
            self.proc.stdin.flush()
            line = self.proc.stdout.readline()
        except OSError:
            line = ""
        if not line:
            code = self.proc.wait()
            return {"code": code, "length": None, "stage": "helper", "last": _last_line(self.err)}
        return json.loads(line)

    def close(self) -> None:
        assert self.proc is not None and self.proc.stdin is not None
        self.proc.stdin.close()
        code = self.proc.wait(timeout=60)
        if code:
            raise CdpError(f"Fast Downward helper exit code {code}: {_last_line(self.err)}")

    def kill(self) -> None:
        """Kill the helper (and its translator or search) unless it has exited (or was
        never started)."""
        if self.proc is None:
            return
        if self.proc.poll() is None:  # not reaped yet: its pid (and group) are still ours
            with contextlib.suppress(ProcessLookupError):  # exited meanwhile
                if os.name == "posix":
                    os.killpg(self.proc.pid, signal.SIGKILL)
                else:  # pragma: no cover
                    self.proc.kill()
            self.proc.wait()
        for stream in (self.proc.stdin, self.proc.stdout):
            if stream is not None:
                stream.close()


def _fd_root() -> Path:
    """up_fast_downward's copy of Fast Downward (fast-downward.py, driver/, builds/)."""
    import importlib.util

    spec = importlib.util.find_spec("up_fast_downward")
    if spec is None or not spec.submodule_search_locations:
        raise CdpError("Fast Downward (up_fast_downward) is not installed")
    return Path(list(spec.submodule_search_locations)[0]) / "downward"


def _last_line(path: Path) -> str:
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError:
        return ""
    return next((ln.strip() for ln in reversed(lines) if ln.strip()), "")


# --- inside the helper process (no unified-planning, no cdp_symbolic state) ---


def _helper_main(fd_root: str, work: str, mode: str) -> None:
    """Read ``{"domain", "problem"}`` lines on stdin, answer one JSON line each."""
    sys.path.insert(0, fd_root)  # FD's driver package, for its aliases and paths
    from driver import aliases, run_components

    sys.path.remove(fd_root)
    try:
        search = run_components.try_get_executable("release", run_components.REL_SEARCH_PATH)
        translate = run_components.try_get_executable("release", run_components.REL_TRANSLATE_PATH)
    except run_components.IncompleteBuildError as err:
        print(err, file=sys.stderr)
        sys.exit(36)  # DRIVER_INPUT_ERROR, as FD's driver exits
    args = SimpleNamespace(search_options=[], portfolio=None)
    aliases.set_options_for_alias("lama-first", args)  # what UP's default alias runs
    bin_dir = str(translate.parent)
    if mode == "fork":
        sys.path.insert(0, bin_dir)
        import fast_downward.translate.main  # noqa: F401 - imported once, forked per goal
    wd = Path(work)
    sas, plan, log = wd / "output.sas", wd / "sas_plan", wd / "log.txt"
    for line in sys.stdin:
        job = json.loads(line)
        sas.unlink(missing_ok=True)
        plan.unlink(missing_ok=True)
        translate_args = [job["domain"], job["problem"], "--sas-file", str(sas)]
        stage, length = "translator", None
        if mode == "fork":
            code = _translate_forked(translate_args, log)
        else:
            code = _translate_spawned(translate_args, log, bin_dir)
        if code == 1:
            code = _TRANSLATE_CRITICAL_ERROR
        if code == 0:
            stage = "search"
            cmd = [str(search), *args.search_options, "--internal-plan-file", str(plan)]
            code = _run_logged(cmd, log, wd, stdin=sas)
            if plan.is_file():
                lines = plan.read_text(encoding="utf-8-sig").splitlines()
                length = sum(1 for ln in lines if not _PLAN_SKIP.match(ln))
        reply = {"code": code, "length": length, "stage": stage, "last": _last_line(log)}
        print(json.dumps(reply), flush=True)


def _run_logged(cmd: list[str], log: Path, cwd: Path, stdin: Path | None = None, **kw: Any) -> int:
    with open(log, "w") as out, open(stdin or os.devnull) as inp:
        try:
            return subprocess.call(
                cmd, stdin=inp, stdout=out, stderr=subprocess.STDOUT, cwd=cwd, **kw
            )
        except OSError as err:
            print(f"{cmd[0]}: {err}", file=out)
            return _DRIVER_CRITICAL_ERROR


def _translate_spawned(args: list[str], log: Path, bin_dir: str) -> int:
    """A fresh ``python -m fast_downward.translate`` (the driver's own call)."""
    path = f"{bin_dir}{os.pathsep}{os.environ.get('PYTHONPATH', '')}".strip(os.pathsep)
    cmd = [sys.executable, "-m", "fast_downward.translate", *args]
    return _run_logged(cmd, log, log.parent, env=dict(os.environ, PYTHONPATH=path))


def _translate_forked(args: list[str], log: Path) -> int:
    """The translator in a forked child of this (never-translating) process."""
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # the child: never returns
        code = 1
        try:
            fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            os.dup2(os.open(os.devnull, os.O_RDONLY), 0)
            os.dup2(fd, 1)
            os.dup2(fd, 2)
            code = _translate_here(args)
        finally:
            try:
                sys.stdout.flush()
                sys.stderr.flush()
            finally:
                os._exit(code)
    return os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])


def _translate_here(args: list[str]) -> int:
    """fast_downward/translate/__main__.py, returning its exit code."""
    import traceback

    from fast_downward.translate import pddl_parser
    from fast_downward.translate.main import main
    from fast_downward.translate.options import set_options

    try:
        set_options(args)
        try:
            main()
        except MemoryError:
            print("\nTranslator ran out of memory, traceback:")
            traceback.print_exc(file=sys.stdout)
            return 20
        except pddl_parser.ParseError as e:
            print(e)
            return 31
    except SystemExit as e:
        if e.code is None or isinstance(e.code, int):
            return e.code or 0
        print(e.code, file=sys.stderr)
        return 1
    except BaseException:
        traceback.print_exc()
        return 1
    return 0


FD_CONFIG = "fast-downward lama-first"  # what OneshotPlanner(name="fast-downward") runs


def _fd_key(model: Any, condition: Sequence[tuple[bool, str]]) -> str:
    import hashlib

    h = hashlib.sha256()
    for part in (FD_CONFIG, model.domain_text, model.problem_text, repr(tuple(condition))):
        h.update(part.encode() + b"\0")
    return h.hexdigest()


def fd_reachable_cached(
    model: Any,
    conditions: dict[str, Sequence[tuple[bool, str]]],
    cache: dict[str, Any],
    progress: Progress = None,
    cleanup: contextlib.ExitStack | None = None,
) -> tuple[dict[str, tuple[bool, int | None]], dict[str, Any]]:
    """:func:`fd_reachable`, asking Fast Downward only about conditions not in ``cache``.

    ``cache`` maps a hash of (planner, domain text, problem text, condition) to the
    earlier ``[solved, plan length]``; Fast Downward is deterministic, so an entry is
    as good as a new run. Returns the results and the cache of the goals seen now.
    ``cleanup``: as for :func:`fd_reachable`.
    """
    keys = {name: _fd_key(model, cond) for name, cond in conditions.items() if cond}
    hits = {
        k: v
        for k, v in cache.items()
        if isinstance(v, list)
        and len(v) == 2
        and isinstance(v[0], bool)
        and (v[1] is None or (type(v[1]) is int and v[1] >= 0))
    }
    todo = {name: conditions[name] for name, k in keys.items() if k not in hits}
    fresh = fd_reachable(model.problem, todo, progress, cleanup) if todo else {}
    out: dict[str, tuple[bool, int | None]] = {}
    new_cache: dict[str, Any] = {}
    for name, k in keys.items():
        ok, length = fresh[name] if name in fresh else tuple(hits[k])
        out[name] = (bool(ok), length)
        new_cache[k] = [bool(ok), length]
    return out, new_cache
