"""Benchmark: ``cdp diagnose`` on the repository's domains (exact pass and whole command).

Times the exact (D, L) pass (``inference.distinct.distinctiveness``) on a fresh
policy bank (cold caches), best of ``--repeat``, and the whole command as a
subprocess (interpreter start, PDDL parse and grounding included). Prints JSON.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from cdp_symbolic.compiler.pipeline import load
from cdp_symbolic.inference.distinct import distinctiveness
from cdp_symbolic.policies.bank import PolicyBank

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--domains", default="kitchen,furniture")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    out = {}
    for name in args.domains.split(","):
        d = ROOT / "domains" / name
        t0 = time.perf_counter()
        dom = load(d)
        t_load = time.perf_counter() - t0
        best_wall = best_cpu = float("inf")
        for _ in range(args.repeat):
            bank = PolicyBank(dom.goals, dom.bank.vocab)
            w0, c0 = time.perf_counter(), time.process_time()
            res = distinctiveness(bank)
            best_wall = min(best_wall, time.perf_counter() - w0)
            best_cpu = min(best_cpu, time.process_time() - c0)
        w0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "cdp_symbolic.cli", "diagnose", str(d), "--json"],
            check=True,
            capture_output=True,
        )
        t_cli = time.perf_counter() - w0
        ets = [float(g.expected_id_steps) for g in res.identification]
        out[name] = {
            "goals": len(res.goals),
            "states": res.states,
            "state_bound": res.state_bound,
            "wcd_max": res.wcd_max,
            "expected_id_steps_range": [round(min(ets), 4), round(max(ets), 4)],
            "load_s": round(t_load, 3),
            "pass_wall_s": round(best_wall, 3),
            "pass_cpu_s": round(best_cpu, 3),
            "command_wall_s": round(t_cli, 3),
        }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
