"""Benchmark: a live session's ``propose()`` on the kitchen with the paper's tree.

Issue 21's target: p90 < 50 ms per ``CollabSession.propose()`` (``cdp``: depth 4,
robot top-5, human top-5). Its peer is today's ``cdp eval`` decision, the bare
``policy.decide`` that ``scenarios.collab.Play`` calls for every robot turn (the same
search, without the proposal's reasons: belief top 3, M(s, H), the runner-up). Both
run on the same robot turns: the eval episodes ``(seed, goal, trial 0)`` of every
sampled goal, a simulated human, one shared search cache per side (as ``cdp eval``
shares one per method in a worker), each side in a fresh cache. ``--cold`` also times
the first proposal of a fresh session with a fresh cache (a server's first reply).
Wall and CPU time are both reported: on a shared machine the wall time grows with
the load (``load_average_1min``), the CPU time much less. Prints one JSON object
(times in ms).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

from cdp_symbolic.compiler.pipeline import load
from cdp_symbolic.evaluation.options import EvalOptions
from cdp_symbolic.session import CollabSession, Workbench

ROOT = Path(__file__).resolve().parent.parent


def _pct(xs: list[float], q: float) -> float:
    ys = sorted(xs)
    return ys[min(len(ys) - 1, int(round(q * (len(ys) - 1))))]


def summary(xs: list[float]) -> dict[str, float]:
    ms = [1000.0 * x for x in xs]
    return {
        "n": len(ms),
        "p50_ms": round(_pct(ms, 0.5), 2),
        "p90_ms": round(_pct(ms, 0.9), 2),
        "max_ms": round(max(ms), 2),
        "mean_ms": round(statistics.fmean(ms), 2),
    }


def play(dom, method: str, goals: list[int], seed: int) -> dict[str, dict[str, list[float]]]:
    """Every robot turn of the sampled goals' episodes, timed (wall and this process's
    CPU): ``propose`` (the session) and ``decide`` (the eval loop's bare decision), each
    side with its own cache, the two interleaved goal by goal so that a change of the
    machine's load hits both alike."""
    sides = {k: Workbench(dom.task, dom.bank, EvalOptions(), seed) for k in ("decide", "propose")}
    times: dict[str, dict[str, list[float]]] = {k: {"wall": [], "cpu": []} for k in sides}
    for g in goals:
        for side, wb in sides.items():
            s = CollabSession(dom, method, None, seed, g, True, 0, workbench=wb)
            while not s.finished:
                if s.turn == "human":
                    s.human_turn()
                    continue
                t0, c0 = time.perf_counter(), time.process_time()
                if side == "propose":
                    s.propose()
                else:
                    s.play.decide()
                times[side]["wall"].append(time.perf_counter() - t0)
                times[side]["cpu"].append(time.process_time() - c0)
                s.robot_turn()
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--domain", default=str(ROOT / "domains" / "kitchen"))
    ap.add_argument("--method", default="cdp")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--goals", type=int, default=10, help="goals sampled evenly from the bank")
    ap.add_argument("--cold", action="store_true", help="also time fresh sessions' first reply")
    args = ap.parse_args()
    t0 = time.perf_counter()
    dom = load(args.domain)
    load_s = time.perf_counter() - t0
    n = len(dom.bank)
    goals = sorted({round(i * n / args.goals) for i in range(args.goals)} & set(range(n)))
    times = play(dom, args.method, goals, args.seed)
    propose, decide = times["propose"]["wall"], times["decide"]["wall"]
    out: dict = {
        "bench": "live propose() vs cdp eval decision",
        "domain": dom.name,
        "method": args.method,
        "goals": len(goals),
        "seed": args.seed,
        "load_s": round(load_s, 2),
        "propose": summary(propose),
        "eval_decide": summary(decide),
        "p90_ratio": round(_pct(propose, 0.9) / _pct(decide, 0.9), 3),
        "propose_cpu": summary(times["propose"]["cpu"]),
        "eval_decide_cpu": summary(times["decide"]["cpu"]),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "target_p90_ms": 50.0,
    }
    out["meets_target"] = out["propose"]["p90_ms"] < 50.0
    if args.cold:
        cold = []
        for g in goals[:5]:
            s = CollabSession(dom, args.method, None, args.seed, g, True, 0)
            s.human_turn()
            t1 = time.perf_counter()
            s.propose()
            cold.append(time.perf_counter() - t1)
        out["cold_first_propose"] = summary(cold)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
