"""Benchmark: starting on a compiled domain (no unified-planning) against the full load.

Peers, each in a fresh Python process, run in alternation so that the machine's load
falls on both alike:

- ``cdp belief DOMAIN --history H --json``: the fast path (the domain's build is
  fresh) against the same command with ``--build`` naming an empty folder (the build
  is not used: unified-planning imports and parses, as every call did before);
- a session's start: import the pipeline and ``load(DOMAIN)``, timed inside the
  process (and the whole process's CPU time), fast against full;
- ``cdp belief --batch``: many histories through one process, per history.

Children run with bytecode caching on (in a temporary ``PYTHONPYCACHEPREFIX``, after
one warm-up run of each peer), as an installed toolkit runs; ``PYTHONDONTWRITEBYTECODE``
would make every child recompile every module. CPU seconds are reported beside wall
seconds: on a busy machine the wall times grow with the load, the CPU times much less.
Prints one JSON object; the build must be fresh (``cdp-compile DOMAIN`` first), else
exit 2.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HISTORY = "human:(gather oats), robot:(gather yogurt), human:(gather eating_spoon)"
SESSION = """
import sys, time
t0 = time.perf_counter()
from cdp_symbolic.compiler.pipeline import load
dom = load(sys.argv[1], build=sys.argv[2] or None)
dt = time.perf_counter() - t0
up = any(m.split(".")[0] == "unified_planning" for m in sys.modules)
print(dt, int(up), len(dom.bank))
"""


def _child(
    argv: list[str], env: dict[str, str], stdin: bytes | None = None
) -> tuple[float, float, str]:
    """(wall s, cpu s, stdout) of one child process."""
    before = os.times()
    t0 = time.perf_counter()
    out = subprocess.run(argv, input=stdin, capture_output=True, env=env, check=False)
    wall = time.perf_counter() - t0
    after = os.times()
    if out.returncode != 0:
        sys.exit(f"bench_load: {' '.join(argv[:6])} ... failed:\n{out.stderr.decode()}")
    cpu = (after.children_user - before.children_user) + (
        after.children_system - before.children_system
    )
    return wall, cpu, out.stdout.decode()


def _summary(xs: list[float]) -> dict[str, float]:
    return {
        "median": round(statistics.median(xs), 3),
        "min": round(min(xs), 3),
        "max": round(max(xs), 3),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--domain", default=str(ROOT / "domains" / "kitchen"))
    ap.add_argument("--build", help="the domain's artifacts (default: build/<name>)")
    ap.add_argument("--repeat", type=int, default=5, help="runs of each peer")
    ap.add_argument("--batch", type=int, default=200, help="histories in the batch run")
    args = ap.parse_args()

    from cdp_symbolic.compiler.loaded import check_build, input_files
    from cdp_symbolic.htn import find_specs
    from cdp_symbolic.htn.loader import spec_files
    from cdp_symbolic.pddl import problem_files

    domain = Path(args.domain)
    files = input_files(
        domain / "domain.pddl", problem_files(domain)[0], spec_files(find_specs(domain))
    )
    status = check_build(domain, files, args.build)
    if not status.fresh:
        sys.stderr.write(f"bench_load: {status.build} {status.reason}: run cdp-compile {domain}\n")
        raise SystemExit(2)

    with tempfile.TemporaryDirectory(prefix="cdp-bench-load-") as tmp:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        env["PYTHONPYCACHEPREFIX"] = str(Path(tmp) / "pyc")
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
        nowhere = str(Path(tmp) / "no-build")
        build = args.build or ""
        cli = [sys.executable, "-m", "cdp_symbolic.cli", "belief", str(domain)]
        belief = {
            "fast": [*cli, "--history", HISTORY, "--json", *(["--build", build] if build else [])],
            "full_unified_planning": [*cli, "--history", HISTORY, "--json", "--build", nowhere],
        }
        session = {
            "fast": [sys.executable, "-c", SESSION, str(domain), build],
            "full_unified_planning": [sys.executable, "-c", SESSION, str(domain), nowhere],
        }
        outputs = {}
        for peer, argv in belief.items():  # warm-up: bytecode caches; same answer
            outputs[peer] = json.loads(_child(argv, env)[2])
            _child(session[peer], env)
        assert outputs["fast"] == outputs["full_unified_planning"]

        wall: dict[str, list[float]] = {p: [] for p in belief}
        cpu: dict[str, list[float]] = {p: [] for p in belief}
        start: dict[str, list[float]] = {p: [] for p in belief}
        start_cpu: dict[str, list[float]] = {p: [] for p in belief}
        imported: dict[str, bool] = {}
        for _ in range(args.repeat):
            for peer in belief:
                w, c, _out = _child(belief[peer], env)
                wall[peer].append(w)
                cpu[peer].append(c)
                _w, c, out = _child(session[peer], env)
                dt, up, _n = out.split()
                start[peer].append(float(dt))
                start_cpu[peer].append(c)
                imported[peer] = up == "1"

        lines = "\n".join([HISTORY, "human:(gather oats)", ""] * (args.batch // 3 + 1))
        lines = "\n".join(lines.split("\n")[: args.batch]) + "\n"
        batch_argv = [*cli, "--batch", *(["--build", build] if build else [])]
        b_wall, _b_cpu, b_out = _child(batch_argv, env, lines.encode())
        assert len(b_out.splitlines()) == args.batch

    fast, full = statistics.median(wall["fast"]), statistics.median(wall["full_unified_planning"])
    print(
        json.dumps(
            {
                "domain": domain.name,
                "repeat": args.repeat,
                "cdp_belief_cold_process_s": {
                    p: {**_summary(wall[p]), "cpu_median": round(statistics.median(cpu[p]), 3)}
                    for p in belief
                },
                "cdp_belief_speedup": round(full / fast, 2),
                "session_start_in_process_s": {
                    p: {
                        **_summary(start[p]),
                        "process_cpu_median": round(statistics.median(start_cpu[p]), 3),
                    }
                    for p in belief
                },
                "unified_planning_imported": imported,
                "batch": {
                    "histories": args.batch,
                    "process_s": round(b_wall, 3),
                    "ms_per_history_incl_start": round(1e3 * b_wall / args.batch, 2),
                },
                "loadavg_1min": round(os.getloadavg()[0], 2),
                "cpus": os.cpu_count(),
            }
        )
    )


if __name__ == "__main__":
    main()
