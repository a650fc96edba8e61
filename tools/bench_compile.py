#!/usr/bin/env python3
"""Time ``cdp-compile`` on a domain: cold, after a spec edit, and the unchanged re-run.

Each run is a fresh ``cdp-compile`` process (so imports count). ``cold`` writes a new
output folder; ``edited`` recompiles after a comment is appended to one spec file
(new input hash; Fast Downward's plans come from the folder's cache); ``rerun``
repeats with unchanged inputs. Its peer, ``serial``, runs the same stages one after
another in one fresh process (unified-planning parsed in line, the table and Fast
Downward in process, no workers), so ``speedup`` is the ratio of the two cold walls.
Prints one JSON object: per run the wall time, the CPU time of the process and its
children, and the manifest's stage timings, plus the load average seen.

    python tools/bench_compile.py [domains/kitchen] [--repeat 3] [--no-fd]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _run(cmd: list[str]) -> tuple[float, float]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


SERIAL = """
import sys
import numpy as np
from cdp_symbolic.compiler.compile import Options, _checks, _distinctiveness, _table_spec
from cdp_symbolic.compiler.pipeline import load
from cdp_symbolic.compiler.reachability import fd_reachable_cached
from cdp_symbolic.compiler.table_job import table_parts
from cdp_symbolic.timing import Timer

opts = Options(fd=sys.argv[2] == "fd")
dom = load(sys.argv[1])  # unified-planning parses in line
_checks(dom, opts, np.random.default_rng(opts.seed), Timer(), None)
_distinctiveness(dom)
table_parts(dom.bank, _table_spec(opts))
if opts.fd:
    fd_reachable_cached(dom.model, {g.name: g.condition for g in dom.goals.goals}, {})
"""


def _copy(domain: Path, scratch: Path) -> tuple[Path, Path]:
    """domain and its specs under scratch/domains, scratch/htn_specs (editable copies)."""
    from cdp_symbolic.htn import find_specs

    specs = find_specs(domain)
    dom = scratch / "domains" / domain.name
    shutil.copytree(domain, dom)
    dest = scratch / "htn_specs" / (specs.name)
    (shutil.copytree if specs.is_dir() else shutil.copy)(specs, dest)
    return dom, dest


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("domain", nargs="?", default="domains/kitchen")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each kind (default 3)")
    ap.add_argument("--no-fd", action="store_true", help="pass --no-fd to cdp-compile")
    args = ap.parse_args(argv)
    exe = str(Path(sys.executable).parent / "cdp-compile")
    runs: dict[str, list[dict[str, object]]] = {"cold": [], "edited": [], "rerun": [], "serial": []}
    load = [os.getloadavg()[0]]
    for _ in range(args.repeat):
        with tempfile.TemporaryDirectory(prefix="bench_compile_") as tmp:
            dom, specs = _copy(Path(args.domain), Path(tmp))
            out = Path(tmp) / "build"
            cmd = [exe, str(dom), "--out", str(out), *(["--no-fd"] if args.no_fd else [])]
            for kind in ("cold", "edited", "rerun"):
                if kind == "edited":
                    spec = sorted(specs.glob("*.yaml"))[0] if specs.is_dir() else specs
                    with spec.open("a", encoding="utf-8") as fh:
                        fh.write("# edited by bench_compile\n")
                wall, cpu = _run(cmd)
                m = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
                stages = m["timings"] if kind != "rerun" else {"unchanged?": None}
                runs[kind].append(
                    {"wall_s": round(wall, 3), "cpu_s": round(cpu, 3), "stages_s": stages}
                )
                load.append(os.getloadavg()[0])
            wall, cpu = _run(
                [sys.executable, "-c", SERIAL, str(dom), "nofd" if args.no_fd else "fd"]
            )
            runs["serial"].append({"wall_s": round(wall, 3), "cpu_s": round(cpu, 3)})
            load.append(os.getloadavg()[0])
    summary = {
        kind: {
            "median_wall_s": statistics.median(r["wall_s"] for r in rs),  # type: ignore[misc]
            "median_cpu_s": statistics.median(r["cpu_s"] for r in rs),  # type: ignore[misc]
            "runs": rs,
        }
        for kind, rs in runs.items()
    }
    print(
        json.dumps(
            {
                "domain": args.domain,
                "fd": not args.no_fd,
                "cpus": os.cpu_count(),
                "load_average_1min": [round(x, 2) for x in load],
                "speedup": round(
                    summary["serial"]["median_wall_s"] / summary["cold"]["median_wall_s"], 2
                ),
                **summary,
            },
            indent=2,
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
