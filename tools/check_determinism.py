"""Same bytes on every CPU: compile and evaluate under several numeric kernels, compare.

    python tools/check_determinism.py [--domain DIR] [--compile DIR] [--goals A,B]
        [--methods m,n] [--configs default,openblas-prescott,numpy-no-avx2]

Each configuration runs ``cdp-compile`` and a small ``cdp eval`` in a fresh process:
the default kernels; ``OPENBLAS_CORETYPE=Prescott`` (OpenBLAS's plain SSE3 kernels,
which every x86-64 CPU runs; they add a dot product's terms in another order than
the Haswell or SkylakeX kernels); and, where this CPU has AVX2, numpy with its AVX2
loops switched off (``NPY_DISABLE_CPU_FEATURES=X86_V3``). The compile's
``cdp_table.json`` and manifest (without timings) and the eval's ``episodes.jsonl``,
``results.json`` and ``results.md`` must be byte-identical across them. Prints one
JSON object; exit 1 when any file differs.

The default goals and methods are the episodes whose robot steps differed between
Prescott and Haswell before the planner's dot products were put in a fixed order,
plus a method of each other cost family.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOALS = "Avocado Stew,Plain Oatmeal,Fruit Nut Parfait,Fruit Chocolate Parfait"
METHODS = "cdp,cdp-general,vanilla-cdp,igm-original,bd-original,recursive-bayes"
COMPARED = (
    "k/cdp_table.json",
    "k/manifest.json",
    "e/episodes.jsonl",
    "e/results.json",
    "e/results.md",
)


def configs() -> dict[str, dict[str, str]]:
    out: dict[str, dict[str, str]] = {"default": {}, "openblas-prescott": {}}
    out["openblas-prescott"]["OPENBLAS_CORETYPE"] = "Prescott"
    try:
        from numpy._core._multiarray_umath import __cpu_baseline__, __cpu_features__

        if __cpu_features__.get("X86_V3") and "X86_V3" not in __cpu_baseline__:
            out["numpy-no-avx2"] = {"NPY_DISABLE_CPU_FEATURES": "X86_V3"}
    except ImportError:  # another numpy layout: skip that configuration
        pass
    return out


def run(env_extra: dict[str, str], out: Path, args: argparse.Namespace) -> float:
    env = {**os.environ, "PYTHONPATH": str(ROOT), **env_extra}
    for key in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES"):
        if key not in env_extra:
            env.pop(key, None)
    t0 = time.perf_counter()
    cli = [sys.executable, "-m", "cdp_symbolic.cli"]
    steps = [
        [*cli, "compile", args.compile or args.domain, "--out", str(out / "k")],
        [*cli, "eval", args.domain, "--goals", args.goals, "--methods", args.methods]
        + ["--trials", "1", "--seed", "0", "--out", str(out / "e")],
    ]
    for cmd in steps:
        done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
        if done.returncode:
            raise SystemExit(f"{' '.join(cmd)} failed ({done.returncode}): {done.stderr[-2000:]}")
    return time.perf_counter() - t0


def content(path: Path) -> bytes:
    if path.name == "manifest.json":
        manifest = json.loads(path.read_text(encoding="utf-8"))
        manifest.pop("timings", None)
        return json.dumps(manifest, sort_keys=True).encode()
    return path.read_bytes()


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--domain", default="domains/kitchen")
    p.add_argument("--goals", default=GOALS)
    p.add_argument("--methods", default=METHODS)
    p.add_argument("--compile", default=None, help="the domain to compile (default: --domain)")
    p.add_argument("--configs", default=None, help="a subset of the configurations, by name")
    args = p.parse_args()
    chosen = configs()
    if args.configs:
        chosen = {k: v for k, v in chosen.items() if k in args.configs.split(",")}
    seconds: dict[str, float] = {}
    files: dict[str, dict[str, bytes]] = {}
    with tempfile.TemporaryDirectory(prefix="cdp-det-") as tmp:
        for name, env in chosen.items():
            out = Path(tmp) / name
            seconds[name] = round(run(env, out, args), 1)
            files[name] = {f: content(out / f) for f in COMPARED}
    ref = next(iter(files))
    differs = {
        name: [f for f in COMPARED if got[f] != files[ref][f]]
        for name, got in files.items()
        if name != ref
    }
    episodes = files[ref]["e/episodes.jsonl"].count(b"\n")
    report = {
        "configs": list(files),
        "domain": args.domain,
        "episodes": episodes,
        "equal": not any(differs.values()),
        "differs_from_default": differs,
        "seconds": seconds,
    }
    print(json.dumps(report))
    return 0 if report["equal"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
