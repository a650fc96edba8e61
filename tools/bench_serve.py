#!/usr/bin/env python3
"""Load-test ``cdp serve``: concurrent sessions play full episodes; one JSON object.

Usage::

    python tools/bench_serve.py                              # kitchen, 50 sessions
    python tools/bench_serve.py --domain domains/furniture --sessions 20

A real server process on 127.0.0.1 (a free port, a temporary database) serves
``--sessions`` clients at once, each a thread playing one episode to the end with a
goal-following person (goals cycled, seed = the client's index). Every reply's wall
time is measured at the client. Afterwards every session's turns in the database are
checked against what its client saw (none lost, none twice). The peer is the same
episodes played in this process on the Session API directly (no HTTP, no SQLite),
one after another: its per-turn time is what the server adds its overhead to.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sqlite3
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from cdp_symbolic.compiler.pipeline import load  # noqa: E402
from cdp_symbolic.serve.client import ApiClient, ServerProcess, goal_follower  # noqa: E402
from cdp_symbolic.session import CollabSession, Workbench  # noqa: E402

MAX_TURNS = 500  # per episode: a bound the episodes never reach


def pct(xs: list[float], q: float) -> float:
    return round(float(np.quantile(np.asarray(xs), q)) * 1000, 1) if xs else 0.0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--domain", default=str(ROOT / "domains" / "kitchen"))
    p.add_argument("--sessions", type=int, default=50)
    p.add_argument("--method", default="cdp")
    args = p.parse_args()
    if not 1 <= args.sessions <= 500:
        sys.exit("--sessions: expected an integer in [1, 500]")
    dom = load(args.domain, parse_up=False)
    goals = list(dom.bank.names)
    tmp = Path(tempfile.mkdtemp(prefix="cdp-bench-serve-"))
    try:
        t0 = time.perf_counter()
        srv = ServerProcess(
            args.domain,
            tmp / "db" / "sessions.db",
            "--max-open",
            str(args.sessions),
            log=tmp / "server.log",
        ).start()
        startup = time.perf_counter() - t0

        def episode(i: int) -> tuple[str, list, list[float]]:
            c = ApiClient(srv.base)
            goal = goals[i % len(goals)]
            choose = goal_follower(dom.bank, goal)
            r = c.create(f"p{i}", method=args.method, goal=goal, seed=i)
            sid, state, seen, times = r["id"], r["state"], [], []
            while not state["finished"] and len(seen) < MAX_TURNS:
                step = choose(state)
                t = time.perf_counter()
                resp = c.human(sid, r["token"], step=step)
                times.append(time.perf_counter() - t)
                seen.append(("human", step))
                if resp["robot"] is not None:
                    seen.append(("robot", resp["robot"]["step"]))
                state = resp["state"]
            c.close()
            return sid, seen, times

        try:
            t1 = time.perf_counter()
            with ThreadPoolExecutor(args.sessions) as pool:
                results = list(pool.map(episode, range(args.sessions)))
            wall = time.perf_counter() - t1
        finally:
            srv.stop()
        raw = sqlite3.connect(srv.db)
        lost = dup = 0
        for sid, seen, _ in results:
            rows = raw.execute(
                "SELECT idx, agent, step FROM turns WHERE session_id = ? ORDER BY idx", (sid,)
            ).fetchall()
            stored = [(a, s) for _, a, s in rows]
            lost += sum(1 for t in seen if t not in stored) + max(0, len(seen) - len(stored))
            dup += len(rows) - len({i for i, _, _ in rows}) + max(0, len(stored) - len(seen))
        raw.close()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    replies = [t for _, _, ts in results for t in ts]
    # the peer: the same episodes on the Session API, in this process, one by one
    wb = Workbench(dom.task, dom.bank)
    peer: list[float] = []
    for i, (_, seen, _) in enumerate(results):
        s = CollabSession(dom, args.method, None, i, goal=goals[i % len(goals)], workbench=wb)
        for agent, step in seen:  # the client's turns; the robot's decided again
            if agent == "human":
                t = time.perf_counter()
                s.observe("human", step)
                if not s.finished:
                    s.propose()
                peer.append(time.perf_counter() - t)
            else:
                s.observe("robot", step)
    print(
        json.dumps(
            {
                "domain": dom.name,
                "method": args.method,
                "sessions": args.sessions,
                "episodes_finished": len(results),
                "replies": len(replies),
                "turns_stored": sum(len(seen) for _, seen, _ in results),
                "turns_lost": lost,
                "turns_duplicated": dup,
                "reply_ms": {
                    "p50": pct(replies, 0.5),
                    "p90": pct(replies, 0.9),
                    "p99": pct(replies, 0.99),
                    "max": pct(replies, 1.0),
                },
                "in_process_turn_ms": {"p50": pct(peer, 0.5), "p90": pct(peer, 0.9)},
                "wall_seconds": round(wall, 2),
                "replies_per_second": round(len(replies) / wall, 1),
                "server_startup_seconds": round(startup, 2),
                "bind": "127.0.0.1",
            }
        )
    )
    return 0 if lost == 0 and dup == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
