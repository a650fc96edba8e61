"""``cdp-compile``: check a domain and its specs, compile the banks, precompute CDPs.

Reads like a table of contents: each stage is one call, timed by the Timer.
"""

from __future__ import annotations

import json
import statistics
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cdp_symbolic import __version__
from cdp_symbolic.artifacts import dumps, input_hash, write_dir_atomic
from cdp_symbolic.compiler.pipeline import Domain, Progress, Timer, default_out, load, rng_for
from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.inference.cdp import decisive_steps
from cdp_symbolic.inference.divergence import DIVERGENCES
from cdp_symbolic.inference.precompute import CdpTable, precompute
from cdp_symbolic.policies.checks import CheckResult, check_executable, check_no_dead_ends

FORMAT = 1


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


@dataclass(frozen=True, slots=True)
class CompileReport:
    manifest: dict[str, Any]
    out: Path
    written: bool


def _summary(table: CdpTable, dom: Domain, top: int, theta_given: bool) -> dict[str, Any]:
    vals = sorted(table.scores.values())
    q = statistics.quantiles(vals, n=4) if len(vals) > 1 else [vals[0]] * 3
    hist_edges = [vals[0] + (vals[-1] - vals[0]) * k / 10 for k in range(11)]
    hist = [0] * 10
    for v in vals:
        k = min(9, int((v - vals[0]) / (vals[-1] - vals[0]) * 10)) if vals[-1] > vals[0] else 0
        hist[k] += 1
    everyone = list(range(len(dom.bank)))
    best = []
    for done, m in sorted(table.cdps().items(), key=lambda t: (-t[1], t[0]))[:top]:
        best.append({
            "done": dom.bank.vocab.names(done),
            "M": round(m, 6),
            "decisive": [{"step": d.step, "goals": list(d.goals)}
                         for d in decisive_steps(dom.bank, done, everyone, limit=4)],
        })
    return {
        "divergence": table.divergence, "theta": table.theta,
        "theta_rule": "given" if theta_given else "95th percentile of M(s,{})",
        "state_space": "exact" if table.exact else f"sampled ({table.samples_per_goal} "
                                                   "linearizations per goal, all prefixes)",
        "states": len(vals), "num_cdps": len(table.cdps()),
        "M": {"min": vals[0], "q1": q[0], "median": q[1], "q3": q[2], "max": vals[-1],
              "mean": statistics.fmean(vals)},
        "histogram": {"edges": [round(e, 6) for e in hist_edges], "counts": hist},
        "top": best,
    }


def _table_json(table: CdpTable, dom: Domain) -> str:
    rows = [[dom.bank.vocab.names(d), round(m, 12)] for d, m in sorted(table.scores.items())]
    return dumps({"divergence": table.divergence, "theta": table.theta, "exact": table.exact,
                  "states": rows})


def _failure(dom: Domain, failures: tuple[CheckResult, ...], fd_fail: list[str]) -> CdpInputError:
    """One input error for the failed semantic checks, at the first failing goal."""
    lines = [f"goal {f.goal!r}: {f.describe()}" for f in failures]
    lines += [f"goal {name!r}: Fast Downward found no plan for its condition" for name in fd_fail]
    first = failures[0].goal if failures else fd_fail[0]
    where = dom.goals.get(first).where  # type: ignore[union-attr]
    more = f" (and {len(lines) - 1} more: " + "; ".join(lines[1:]) + ")" if len(lines) > 1 else ""
    return CdpInputError(lines[0] + more, path=where.path, line=where.line, col=where.col,
                         hint="the shortest failing prefix is shown in brackets")


def compile_domain(domain_dir: Path | str, out: Path | str | None = None,
                   specs: Path | str | None = None, opts: Options = Options(),
                   progress: Progress | None = None) -> CompileReport:
    """Run every stage; a failed check raises (CdpInputError) and nothing is written."""
    if opts.divergence not in DIVERGENCES:
        raise CdpInputError(f"unknown divergence {opts.divergence!r}; expected one of "
                            f"{sorted(DIVERGENCES)}", path="--divergence")
    timer = Timer()
    dom = load(domain_dir, specs, timer=timer)
    rng = rng_for(opts.seed)
    out_dir = Path(out) if out is not None else default_out(dom.domain_dir)
    n = len(dom.bank)

    with timer.stage("executable"):
        results = []
        for k, g in enumerate(dom.bank.goals):
            results.append(check_executable(dom.task, g, opts.check_limit, opts.samples, rng))
            if progress:
                progress("executability", k + 1, n)
    with timer.stage("dead ends"):
        dead = [check_no_dead_ends(dom.task, g, rng, opts.samples // 4 or 1)
                for g, r in zip(dom.bank.goals, results, strict=True)
                if r.ok] if "robot" in dom.task.agents else []
    failures = tuple(r for r in (*results, *dead) if not r.ok)
    if failures:
        raise _failure(dom, failures, [])
    # Fast Downward runs in subprocesses: start it, compute the CDP table meanwhile.
    from concurrent.futures import ThreadPoolExecutor

    pool = ThreadPoolExecutor(max_workers=1)
    fd_job = None
    if opts.fd:
        from cdp_symbolic.compiler.reachability import fd_reachable

        fd_job = pool.submit(fd_reachable, dom.model.problem,
                             {g.name: g.condition for g in dom.goals.goals})
    with timer.stage("cdp table"):
        table = precompute(dom.bank, opts.divergence, opts.theta, opts.cdp_limit, rng,
                           opts.samples,
                           (lambda k, t: progress("cdp table", k, t)) if progress else None)
    with timer.stage("fast downward (wait)"):
        fd: dict[str, tuple[bool, int | None]] = fd_job.result() if fd_job else {}
    pool.shutdown()

    fd_fail = [name for name, (ok, _) in fd.items() if not ok]
    if fd_fail:
        raise _failure(dom, (), fd_fail)
    goals = []
    for g, res in zip(dom.bank.goals, results, strict=True):
        entry: dict[str, Any] = {
            "name": g.name, "num_steps": len(g.bits), "num_policies": str(g.num_policies),
            "mean_length": g.mean_length, "executable": res.describe(),
        }
        if g.name in fd:
            entry["fd_plan_length"] = fd[g.name][1]
        goals.append(entry)
    options = {k: getattr(opts, k) for k in Options.__slots__}
    files = dom.input_files()
    manifest: dict[str, Any] = {
        "format": FORMAT,
        "domain": dom.name,
        "input_hash": input_hash(files, {**options, "toolkit": __version__, "format": FORMAT}),
        "toolkit_version": __version__,
        "inputs": [f.name for f in files],
        "options": options,
        "grounding": {"objects": len(dom.task.objects), "atoms": len(dom.task.atoms),
                      "actions": len(dom.task.actions), "agents": list(dom.task.agents)},
        "goals": goals,
        "mean_length": statistics.fmean(g.mean_length for g in dom.bank.goals),
        "checks": {
            "static": "passed",
            "executable": "passed",
            "executable_mode": "exact" if all(r.exact for r in results) else "sampled",
            "dead_ends": f"passed ({opts.samples // 4 or 1} samples per goal)" if dead
            else "skipped (no robot agent)",
            "fast_downward": "passed" if opts.fd else "disabled (--no-fd)",
        },
        "cdp": _summary(table, dom, opts.top, opts.theta is not None),
        "timings": dict(timer.timings),
        "files": ["manifest.json", "cdp_table.json"],
    }
    old = out_dir / "manifest.json"
    if old.exists():
        try:
            prev = json.loads(old.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            prev = {}
        if prev.get("input_hash") == manifest["input_hash"] and prev.get("format") == FORMAT:
            return CompileReport(manifest, out_dir, False)
    write_dir_atomic(out_dir, {"manifest.json": dumps(manifest),
                               "cdp_table.json": _table_json(table, dom)})
    return CompileReport(manifest, out_dir, True)
