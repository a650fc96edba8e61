"""``cdp-compile``: check a domain and its specs, compile the banks, precompute CDPs.

:func:`compile_domain` reads like a table of contents, one named stage a line, each
timed by the Timer:

    unchanged? -> workers start -> load (specs, outline checks, ground, banks)
               -> checks -> distinctiveness -> wait for the workers
               -> manifest -> write if changed

Two worker processes (:mod:`~cdp_symbolic.compiler.worker`) overlap the checks,
which are pure Python and keep this process's core: the CDP table
(:mod:`~cdp_symbolic.compiler.table_job`), and unified-planning's reading of the
files followed by Fast Downward (:mod:`~cdp_symbolic.compiler.up_job`). The
grounding reads the checked outlines, so unified-planning's import (about 0.9 s)
is off the critical path; its errors still come first.
"""

from __future__ import annotations

import json
import statistics
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cdp_symbolic import __version__
from cdp_symbolic.artifacts import dumps, input_hash, verify_files, write_dir_atomic
from cdp_symbolic.compiler.pipeline import Domain, default_out, load, rng_for
from cdp_symbolic.compiler.table_job import TableJob, TableSpec
from cdp_symbolic.compiler.up_job import UpJob, UpRequest
from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.grounding.ground import DEFAULT_MAX_GROUND_ACTIONS
from cdp_symbolic.htn import GoalSet
from cdp_symbolic.inference.divergence import DIVERGENCES
from cdp_symbolic.pddl import PddlModel, Source
from cdp_symbolic.pddl.progress import hold
from cdp_symbolic.policies.checks import CheckResult, check_executable, input_error
from cdp_symbolic.policies.deadends import DeadEnds, check_dead_ends
from cdp_symbolic.policies.gymcompat import GymCompat, check_gym_compat
from cdp_symbolic.timing import Progress, Timer

FORMAT = 1
FD_CACHE = "fd_cache.json"
_FD = dict[str, tuple[bool, int | None]]


@dataclass(frozen=True, slots=True)
class Options:
    """What shapes the artifacts (part of the input hash)."""

    seed: int = 0
    samples: int = 200
    check_limit: int = 200_000
    cdp_limit: int = 150_000
    divergence: str = "tv"
    theta: float | None = None
    fd: bool = True
    top: int = 10
    allow_unproved: bool = False  # accept goals past the dead-end search's bound, sampled


@dataclass(frozen=True, slots=True)
class CompileReport:
    manifest: dict[str, Any]
    out: Path
    written: bool
    warnings: tuple[str, ...] = ()


def compile_domain(
    domain_dir: Path | str,
    out: Path | str | None = None,
    specs: Path | str | None = None,
    opts: Options = Options(),
    progress: Progress | None = None,
    *,
    max_ground_actions: int = DEFAULT_MAX_GROUND_ACTIONS,
) -> CompileReport:
    """Run every stage; a failed check raises (CdpInputError) and nothing is written.

    ``max_ground_actions`` bounds grounding (not part of the input hash: it changes
    whether a domain compiles, never what it compiles to)."""
    if opts.divergence not in DIVERGENCES:
        raise CdpInputError(
            f"unknown divergence {opts.divergence!r}; expected one of {sorted(DIVERGENCES)}",
            param="divergence",
        )
    timer = Timer()
    out_dir = Path(out) if out is not None else default_out(Path(domain_dir))
    notes: list[str] = []
    with timer.stage("unchanged?"):
        digest = _input_hash(domain_dir, specs, opts)
        prev = _previous(out_dir, digest, notes)
    if prev is not None:
        return CompileReport({**prev, "timings": dict(timer.timings)}, out_dir, False)
    # the workers import while the specs and the PDDL are read, then get their work;
    # progress is held until every check that can refuse the input has passed, so that
    # a refusal is the first line on stderr (the workers stop before it is dropped)
    with hold(progress) as held:
        table_job = up_job = None
        try:
            table_job = TableJob(_stage_progress(held, "cdp table"))
            up_job = UpJob(_stage_progress(held, "fast downward"))
            dom = load(
                domain_dir,
                specs,
                timer=timer,
                max_ground_actions=max_ground_actions,
                parse_up=False,
                on_checked=lambda goals, model: up_job.submit(
                    _up_request(goals, model, out_dir, opts, notes)
                ),
            )
            table_job.submit(dom.bank, _table_spec(opts))
            results, dead, gym = _checks(dom, opts, rng_for(opts.seed), timer, held)
            with timer.stage("distinctiveness"):
                distinct = _distinctiveness(dom)
            with timer.stage("unified-planning, fast downward (wait)"):
                fd, fd_cache = up_job.fd()
            _refuse_fd_failures(dom, fd)
            held.release()
            with timer.stage("cdp table (wait)"):
                table = table_job.result()
        except CdpInputError:
            # unified-planning read the files right after the outline checks: its
            # verdict comes before any later stage's (the order of the stages)
            earlier = up_job.parse_error() if up_job is not None else None
            if earlier is not None:
                raise earlier from None
            raise
        finally:
            for job in (table_job, up_job):
                if job is not None:
                    job.cancel()  # a no-op once it has answered
    manifest = _manifest(dom, opts, digest, results, dead, gym, fd, table.summary, timer)
    manifest["distinctiveness"] = distinct
    manifest["timings"] = dict(timer.timings)
    files = {"manifest.json": dumps(manifest), "cdp_table.json": table.json_text}
    if fd_cache:
        files[FD_CACHE] = dumps(fd_cache)
    write_dir_atomic(out_dir, files)
    return CompileReport(manifest, out_dir, True, (*notes, *gym.warnings()))


# -- stages ---------------------------------------------------------------------------


def _input_hash(domain_dir: Path | str, specs: Path | str | None, opts: Options) -> str:
    """The hash of the inputs, found without parsing them (a re-run stops here)."""
    from cdp_symbolic.htn import find_specs
    from cdp_symbolic.htn.loader import spec_files
    from cdp_symbolic.pddl import problem_files

    domain_dir = Path(domain_dir)
    specs_path = Path(specs) if specs is not None else find_specs(domain_dir)
    files = [domain_dir / "domain.pddl", problem_files(domain_dir)[0], *spec_files(specs_path)]
    return input_hash(files, {**_options(opts), "toolkit": __version__, "format": FORMAT})


def _options(opts: Options) -> dict[str, Any]:
    # allow_unproved is recorded (and hashed) only when set: the artifacts and input
    # hashes of compiles made without it, before the flag existed, stay the same
    return {
        k: getattr(opts, k)
        for k in Options.__slots__
        if k != "allow_unproved" or opts.allow_unproved
    }


def _previous(out_dir: Path, digest: str, notes: list[str]) -> dict[str, Any] | None:
    """The manifest already in ``out_dir`` if it was made from exactly these inputs and
    the artifacts are what the compile wrote (the marker's sha256); a damaged or edited
    artifact adds a note to ``notes`` and the compile runs again."""
    try:
        prev = json.loads((out_dir / "manifest.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not (
        isinstance(prev, dict) and prev.get("input_hash") == digest and prev.get("format") == FORMAT
    ):
        return None
    bad = verify_files(out_dir, ["manifest.json", "cdp_table.json"])
    if bad is None and not _well_formed(prev):
        bad = (out_dir / "manifest.json", "has fields of the wrong type")
    if bad is not None:
        notes.append(f"warning: {bad[0]}: {bad[1]}; compiling again")
        return None
    return prev


def _well_formed(m: dict[str, Any]) -> bool:
    """The manifest has the fields ``cdp-compile`` prints, of the right types."""
    num, text = (int, float), str

    def ok(x: Any, kind: Any) -> bool:
        return isinstance(x, kind) and not isinstance(x, bool)

    def strs(xs: Any) -> bool:
        return isinstance(xs, list) and all(ok(x, text) for x in xs)

    try:
        c, d = m["cdp"], m.get("distinctiveness", {})
        return (
            ok(m["domain"], text)
            and ok(m["mean_length"], num)
            and all(
                ok(g["name"], text)
                and ok(g["num_steps"], int)
                and ok(g["num_policies"], text)
                and g["num_policies"].isdigit()
                and ok(g["mean_length"], num)
                and ok(g["executable"], text)
                for g in m["goals"]
            )
            and all(ok(k, text) and (ok(v, text) or strs(v)) for k, v in m["checks"].items())
            and all(ok(c[k], text) for k in ("divergence", "state_space"))
            and all(ok(c[k], num) for k in ("theta", "states", "num_cdps"))
            and all(ok(c["M"][k], num) for k in ("min", "median", "max"))
            and all(
                ok(t["M"], num)
                and strs(t["done"])
                and all(ok(x["step"], text) and strs(x["goals"]) for x in t["decisive"])
                for t in c["top"]
            )
            and isinstance(d, dict)
            and (
                "wcd_max" not in d
                or all(strs(p["goals"]) and ok(p["wcd"], int) for p in d["most_ambiguous"])
            )
            and ("wcd_max" in d or not d or ok(d["skipped"], text))
            and all(ok(v, num) for v in m["timings"].values())
        )
    except (KeyError, TypeError, AttributeError):
        return False


def _up_request(
    goals: GoalSet, model: PddlModel, out_dir: Path, opts: Options, notes: list[str]
) -> UpRequest:
    """unified-planning's reading, then Fast Downward per goal condition, reusing the
    last run's plans (``fd_cache.json`` in the output folder, when its sha256 is the
    one the last compile recorded; otherwise a note, and Fast Downward runs again)."""
    cache: Any = {}
    if (out_dir / FD_CACHE).is_file():
        bad = verify_files(out_dir, [FD_CACHE])
        if bad is not None:
            notes.append(f"warning: {bad[0]}: {bad[1]}; Fast Downward runs again")
        else:
            try:
                cache = json.loads((out_dir / FD_CACHE).read_text(encoding="utf-8"))
            except (OSError, ValueError):
                cache = {}
    conditions = {g.name: tuple(g.condition) for g in goals.goals} if opts.fd else None
    return UpRequest(
        Source(model.domain_text, model.domain_path),
        Source(model.problem_text, model.problem_path),
        conditions,
        cache if isinstance(cache, dict) else {},
    )


def _table_spec(opts: Options) -> TableSpec:
    return TableSpec(opts.divergence, opts.theta, opts.cdp_limit, opts.seed, opts.samples, opts.top)


def _stage_progress(progress: Progress | None, stage: str) -> Callable[[int, int], None] | None:
    if progress is None:
        return None
    return lambda k, total: progress(stage, k, total)


def _checks(
    dom: Domain, opts: Options, rng: np.random.Generator, timer: Timer, progress: Progress | None
) -> tuple[list[CheckResult], DeadEnds, GymCompat]:
    """Executability, dead ends, pddlgym compatibility; a failure raises, naming its cause."""
    n = len(dom.bank)
    with timer.stage("executable"):
        results = []
        for k, g in enumerate(dom.bank.goals):
            results.append(check_executable(dom.task, g, opts.check_limit, opts.samples, rng))
            if progress:
                progress("executability", k + 1, n)
    failed = [r for r in results if not r.ok]
    if failed:
        raise input_error(dom.bank, failed)
    with timer.stage("dead ends"):
        dead = check_dead_ends(
            dom.task, dom.bank, rng, opts.samples // 4 or 1, allow_unproved=opts.allow_unproved
        )
    if dead.failures:
        raise input_error(dom.bank, list(dead.failures))
    with timer.stage("pddlgym"):
        gym = check_gym_compat(dom.task, dom.bank)
    gym.refuse()
    return results, dead, gym


def _refuse_fd_failures(dom: Domain, fd: _FD) -> None:
    """One error for the goals whose condition Fast Downward cannot reach, pointing at
    the condition's line (the goal's, when it has none). Goals that fail alike (variants
    of one base, with the same condition from the same line) share one line naming them
    all, as :func:`~cdp_symbolic.policies.checks.input_error` groups the other checks."""
    from cdp_symbolic.errors import Location
    from cdp_symbolic.policies.checks import MAX_LINES, _goal_names

    groups: dict[tuple[Location, tuple[tuple[bool, str], ...]], list[str]] = {}
    for name, (ok, _) in fd.items():
        if not ok:
            goal = dom.goals.get(name)
            assert goal is not None  # fd holds the goals of dom
            where = goal.condition_where[0] if goal.condition_where else goal.where
            groups.setdefault((where, goal.condition), []).append(name)
    if not groups:
        return
    located = [
        (
            where,
            f"{_goal_names(names)}: Fast Downward found no plan for "
            f"{'its' if len(names) == 1 else 'their'} condition",
        )
        for (where, _), names in groups.items()
    ]
    (first, text), rest = located[0], located[1:MAX_LINES]
    lines = [text, *(f"{loc}: error: {msg}" for loc, msg in rest)]
    if len(located) > MAX_LINES:
        lines.append(f"and {len(located) - MAX_LINES} more failing goals")
    raise CdpInputError("\n".join(lines), path=first.path, line=first.line, col=first.col)


DISTINCT_STATES = 500_000  # the compile's budget for the exact (D, L) pass


def _distinctiveness(dom: Domain) -> dict[str, Any]:
    """``cdp diagnose``'s cheap part: wcd_max and the three most ambiguous pairs."""
    from cdp_symbolic.inference.distinct import distinctiveness

    try:
        d = distinctiveness(dom.bank, max_states=DISTINCT_STATES)
    except CdpInputError as err:
        return {"skipped": f"{err.message} (run cdp diagnose with a larger --max-states)"}
    pairs = [
        {
            "goals": [d.goals[i], d.goals[j]],
            "wcd": d.wcd[i][j],
            "witness": list(d.witness.get((i, j), ())),
        }
        for i, j in d.most_ambiguous(3)
    ]
    return {
        "wcd_max": d.wcd_max,
        "most_ambiguous": pairs,
        "see": "cdp diagnose for identification times and revealing steps",
    }


def _manifest(
    dom: Domain,
    opts: Options,
    digest: str,
    results: list[CheckResult],
    dead: DeadEnds,
    gym: GymCompat,
    fd: _FD,
    cdp: dict[str, Any],
    timer: Timer,
) -> dict[str, Any]:
    goals = []
    for g, res in zip(dom.bank.goals, results, strict=True):
        entry: dict[str, Any] = {
            "name": g.name,
            "num_steps": len(g.bits),
            "num_policies": str(g.num_policies),
            "mean_length": g.mean_length,
            "executable": res.describe(),
        }
        if g.name in fd:
            entry["fd_plan_length"] = fd[g.name][1]
        goals.append(entry)
    return {
        "format": FORMAT,
        "domain": dom.name,
        "input_hash": digest,
        "toolkit_version": __version__,
        "inputs": [f.name for f in dom.input_files()],
        "options": _options(opts),
        "grounding": {
            "objects": len(dom.task.objects),
            "atoms": len(dom.task.atoms),
            "actions": len(dom.task.actions),
            "agents": list(dom.task.agents),
        },
        "goals": goals,
        "mean_length": statistics.fmean(g.mean_length for g in dom.bank.goals),
        "checks": {
            "static": "passed",
            "executable": "passed",
            "executable_mode": "exact" if all(r.exact for r in results) else "sampled",
            "dead_ends": dead.describe(),
            **({"dead_ends_not_proved": dead.uncovered_lines()} if dead.uncovered else {}),
            "fast_downward": "passed" if opts.fd else "disabled (--no-fd)",
            "pddlgym": gym.describe(),
        },
        "cdp": cdp,
        "timings": dict(timer.timings),
        "files": ["manifest.json", "cdp_table.json"],
    }
