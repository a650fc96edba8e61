"""Headroom and each method's extra steps on every domain of a generated family.

    python tools/generated_headroom.py studies/generated-small.yaml [--trials 1] [--seed 0]
        [--methods cdp,igm-original,recursive-bayes,passive,oracle] [--keep DIR]

Generates the family (``cdp generate``) into a temporary folder (or ``--keep DIR``),
then for each domain runs ``cdp-compile`` (every check), ``cdp diagnose --json``
(wcd_max) and ``cdp eval --methods ... --trials T --epsilon E`` (E: the domain's
drawn human noise, ``params.json``), and prints one JSON object:
per domain its parameters, wcd_max, E[T_id] per goal, the headroom (passive's mean
extra steps minus the oracle's) and each method's mean extra steps, plus a summary of
where ``cdp`` is ahead of, level with or behind the best other goal-aware method.
Every command runs through the CLI in a child process, as a user would run it.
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
FLOOR_CEILING = ("passive", "oracle")


def cdp(*args: str) -> str:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-m", "cdp_symbolic.cli", *args],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    if done.returncode != 0:
        raise SystemExit(f"cdp {' '.join(args)} failed ({done.returncode}): {done.stderr.strip()}")
    return done.stdout


def compile_domain(domain: Path, out: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-c", "from cdp_symbolic.cli import compile_main; compile_main()"]
    done = subprocess.run(
        [*cmd, str(domain), "--out", str(out)], capture_output=True, text=True, env=env, check=False
    )
    if done.returncode != 0:
        raise SystemExit(f"cdp-compile {domain} failed: {done.stderr.strip()}")


def one(domain: Path, work: Path, methods: str, trials: int, seed: int) -> dict:
    name = domain.name
    params = json.loads((domain / "params.json").read_text())
    t0 = time.perf_counter()
    compile_domain(domain, work / "build" / name)
    diag = json.loads(cdp("diagnose", str(domain), "--json"))
    out = work / "eval" / name
    eps = str(params.get("epsilon", 0.0))  # the human noise the family drew for it
    cdp("eval", str(domain), "--methods", methods, "--trials", str(trials), "--seed", str(seed),
        "--epsilon", eps, "--out", str(out))  # fmt: skip
    res = json.loads((out / "results.json").read_text())
    extra = {m: v["extra_steps"]["mean"] for m, v in res["methods"].items()}
    headroom = round(extra["passive"] - extra["oracle"], 6)
    others = {m: x for m, x in extra.items() if m not in (*FLOOR_CEILING, "cdp")}
    best = min(others.values()) if others else None
    verdict = None
    if "cdp" in extra and best is not None:
        d = extra["cdp"] - best
        verdict = "level" if abs(d) < 1e-9 else ("ahead" if d < 0 else "behind")
    return {
        "params": {k: v for k, v in params.items() if k != "name"},
        "wcd_max": diag["wcd_max"],
        "expected_id_steps": diag["expected_id_steps"],
        "goals": len(diag["goals"]),
        "episodes_per_method": res["methods"]["oracle"]["episodes"],
        "headroom": headroom,
        "extra_steps": extra,
        "cdp_vs_best_other": verdict,
        "seconds": round(time.perf_counter() - t0, 1),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("family")
    ap.add_argument("--methods", default="cdp,igm-original,recursive-bayes,passive,oracle")
    ap.add_argument("--trials", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--keep", help="generate and run into this (new) folder")
    a = ap.parse_args()
    for need in FLOOR_CEILING:
        if need not in a.methods.split(","):
            raise SystemExit(f"--methods must include {need} (the headroom needs it)")
    with tempfile.TemporaryDirectory(prefix="cdp-gen-") as tmp:
        work = Path(a.keep) if a.keep else Path(tmp)
        cdp("generate", a.family, "--out", str(work / "family"))
        domains = sorted((work / "family" / "domains").iterdir())
        rows = {d.name: one(d, work, a.methods, a.trials, a.seed) for d in domains}
    verdicts = [r["cdp_vs_best_other"] for r in rows.values()]
    print(
        json.dumps(
            {
                "family": a.family,
                "methods": a.methods.split(","),
                "trials": a.trials,
                "seed": a.seed,
                "domains": rows,
                "summary": {v: verdicts.count(v) for v in ("ahead", "level", "behind")},
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
