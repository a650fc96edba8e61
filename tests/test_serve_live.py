"""A real ``cdp serve`` process on 127.0.0.1: kill -9 mid-episode and a restart, and
50 concurrent sessions playing full episodes with no turn lost or duplicated."""

from __future__ import annotations

import sqlite3
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

pytest.importorskip("fastapi")
pytest.importorskip("uvicorn")
pytest.importorskip("httpx")
pytest.importorskip("rapidfuzz")

from cdp_symbolic.evaluation.runner import Job, run_here  # noqa: E402
from cdp_symbolic.serve.client import ApiClient, ApiRefused, ServerProcess, goal_follower  # noqa: E402

GOAL = "Plain Parfait"


def stored(db, sid):
    raw = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        return raw.execute(
            "SELECT idx, agent, step FROM turns WHERE session_id = ? ORDER BY idx", (sid,)
        ).fetchall()
    finally:
        raw.close()


def test_kill_9_mid_episode_then_restart_continues(kitchen, root, tmp_path):
    (ep,) = run_here(kitchen.task, kitchen.bank, [Job("cdp", kitchen.bank.index(GOAL), 0)], 0)
    want = [[t.agent, t.step] for t in ep.turns]
    db = tmp_path / "db" / "sessions.db"
    log = tmp_path / "server.log"
    srv = ServerProcess(root / "domains" / "kitchen", db, log=log).start()
    try:
        c = ApiClient(srv.base)
        r = c.create("p0", goal=GOAL, seed=0)
        sid, tok = r["id"], r["token"]
        for k in (0, 2):
            c.human(sid, tok, step=want[k][1])
        assert [(a, s) for _, a, s in stored(db, sid)] == [tuple(t) for t in want[:4]]
        # a step in flight when the server dies: kept whole (with or without the robot's
        # reply, which a restart then makes) or lost whole, never half
        flight = threading.Thread(
            target=_swallow, args=(c.human, sid, tok), kwargs={"step": want[4][1]}
        )
        flight.start()
        time.sleep(0.05)
        srv.kill()
        flight.join(timeout=60)
        c.close()
    finally:
        srv.stop()
    kept = stored(db, sid)
    assert [(a, s) for _, a, s in kept] == [tuple(t) for t in want[: len(kept)]]
    assert [i for i, _, _ in kept] == list(range(1, len(kept) + 1))
    assert len(kept) in (4, 5, 6)
    srv = ServerProcess(root / "domains" / "kitchen", db, log=log).start()
    try:
        c = ApiClient(srv.base)
        s = c.state(sid, tok)
        n = len(s["done"])
        assert n in (4, 6) and s["done"] == want[:n]  # a cut-off robot reply was made
        assert s["turn"] == "human" and s["robot_last"]["step"] == want[n - 1][1]
        for k in range(n, len(want), 2):
            resp = c.human(sid, tok, step=want[k][1])
            if k + 1 < len(want):
                assert resp["robot"]["step"] == want[k + 1][1]
        final = c.state(sid, tok)
        assert final["finished"] and final["done"] == want
        assert c.log(sid, tok)["finished"]
        c.close()
    finally:
        srv.stop()
    assert [(a, s) for _, a, s in stored(db, sid)] == [tuple(t) for t in want]


def _swallow(fn, *args, **kw):
    try:
        fn(*args, **kw)
    except Exception:  # the server died under the request: that is the test
        pass


SESSIONS = 50


def test_50_concurrent_sessions_lose_and_duplicate_nothing(furniture, root, tmp_path):
    db = tmp_path / "db" / "sessions.db"
    goals = list(furniture.bank.names)
    srv = ServerProcess(
        root / "domains" / "furniture", db, "--max-open", str(SESSIONS), log=tmp_path / "server.log"
    ).start()

    def episode(i: int) -> tuple[str, list, dict, float]:
        c = ApiClient(srv.base)
        goal = goals[i % len(goals)]
        choose = goal_follower(furniture.bank, goal)
        r = c.create(f"p{i}", goal=goal, seed=i)
        sid, tok, state = r["id"], r["token"], r["state"]
        seen: list[list] = []
        slowest = 0.0
        for _ in range(200):  # bounded: an episode has at most 2 x |vocab| turns
            if state["finished"]:
                break
            step = choose(state)
            t0 = time.perf_counter()
            resp = c.human(sid, tok, step=step)
            slowest = max(slowest, time.perf_counter() - t0)
            seen.append(["human", step])
            if resp["robot"] is not None:
                seen.append(["robot", resp["robot"]["step"]])
            state = resp["state"]
        c.close()
        return sid, seen, state, slowest

    try:
        with ThreadPoolExecutor(SESSIONS) as pool:
            results = list(pool.map(episode, range(SESSIONS)))
        c = ApiClient(srv.base)
        for i in range(SESSIONS):  # finished sessions do not count against the bound
            c.create(f"extra{i}")
        with pytest.raises(ApiRefused) as err:  # the bound on open sessions holds
            c.create("one-too-many")
        assert err.value.status == 503
        c.close()
    finally:
        srv.stop()
    assert len({sid for sid, *_ in results}) == SESSIONS
    total = 0
    for sid, seen, state, _ in results:
        assert state["finished"], sid
        assert state["done"] == seen  # what the client saw, turn for turn
        rows = stored(db, sid)
        assert [[a, s] for _, a, s in rows] == seen  # nothing lost or duplicated
        assert [i for i, _, _ in rows] == list(range(1, len(rows) + 1))
        total += len(rows)
    raw = sqlite3.connect(db)
    assert raw.execute("SELECT count(*) FROM turns").fetchone()[0] == total
    assert (
        raw.execute("SELECT count(*) FROM sessions WHERE finished IS NULL").fetchone()[0]
        == SESSIONS
    )
    raw.close()


def test_the_example_client_plays_one_episode(root, tmp_path):
    import subprocess
    import sys

    db = tmp_path / "db" / "sessions.db"
    with ServerProcess(root / "domains" / "furniture", db, log=tmp_path / "server.log") as srv:
        out = subprocess.run(
            [sys.executable, str(root / "examples" / "play_http.py"), "Chair", srv.base],
            capture_output=True,
            text=True,
            timeout=300,
        )
    assert out.returncode == 0, out.stderr
    n = int(out.stdout.strip().splitlines()[-1].split()[2])
    raw = sqlite3.connect(db)
    assert raw.execute("SELECT count(*) FROM turns").fetchone()[0] == n > 0
    assert raw.execute("SELECT finished FROM sessions").fetchone()[0] is not None
    raw.close()
