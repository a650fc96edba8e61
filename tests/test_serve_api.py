"""The JSON API through Starlette's TestClient: a full episode equals cdp eval's, every
error case is a 4xx {"error"} that changes nothing, studies, privacy, restarts."""

from __future__ import annotations

import json
import sqlite3

import pytest

pytest.importorskip("fastapi")
pytest.importorskip("rapidfuzz")
pytest.importorskip("httpx")

from fastapi.testclient import TestClient  # noqa: E402

from cdp_symbolic.evaluation.options import EvalOptions  # noqa: E402
from cdp_symbolic.evaluation.runner import Job, run_here  # noqa: E402
from cdp_symbolic.serve.app import build_app  # noqa: E402
from cdp_symbolic.serve.game import collab_domain  # noqa: E402
from cdp_symbolic.serve.service import Service  # noqa: E402
from cdp_symbolic.serve.store import open_store  # noqa: E402
from cdp_symbolic.serve.study import load_study  # noqa: E402

CONTRACT = {"turn", "done", "legal", "finished", "robot_last"}
GOAL = "Plain Parfait"


@pytest.fixture(scope="module")
def domain(kitchen, root):
    return collab_domain(kitchen, root / "domains" / "kitchen")


def make(domain, db, study=None):
    store = open_store(db, {"domain": "kitchen", "epsilon": "0.0"})
    svc = Service(domain, store, method="cdp", options=EvalOptions(), study=study, max_open=50)
    return svc, TestClient(build_app(svc))


def auth(token):
    return {"Authorization": f"Bearer {token}"}


def eval_episode(domain, method, goal, trial=0, seed=0):
    dom = domain.loaded
    (ep,) = run_here(dom.task, dom.bank, [Job(method, dom.bank.index(goal), trial)], seed)
    return ep


def play_like(client, sid, token, ep):
    """Play the eval episode's human steps; every robot reply must be the episode's."""
    turns = list(ep.turns)
    state = None
    for i in range(0, len(turns), 2):
        h = turns[i]
        assert h.agent == "human"
        r = client.post(f"/api/sessions/{sid}/human", json={"step": h.step}, headers=auth(token))
        assert r.status_code == 200, r.text
        body = r.json()
        assert body["parsed"] == h.step and body["candidates"] == []
        state = body["state"]
        if i + 1 < len(turns):
            assert body["robot"]["step"] == turns[i + 1].step
            assert body["robot"]["why"]
        else:
            assert body["robot"] is None
    return state


def test_a_full_episode_equals_cdp_evals(domain, tmp_path):
    svc, c = make(domain, tmp_path / "db" / "sessions.db")
    ep = eval_episode(domain, "cdp", GOAL)
    r = c.post(
        "/api/sessions", json={"method": "cdp", "goal": GOAL, "seed": 0, "participant": "p0"}
    )
    assert r.status_code == 200, r.text
    created = r.json()
    assert set(created) == {"id", "token", "state"} and len(created["token"]) == 32
    s0 = created["state"]
    assert CONTRACT <= set(s0) and s0["turn"] == "human" and s0["done"] == []
    assert s0["robot_last"] is None and s0["finished"] is False and s0["legal"]
    shelf = {p["predicate"]: p["items"] for p in s0["view"]["places"]}
    assert "oats" in shelf["in-storage"] and "pan" in shelf["at-workspace"]
    final = play_like(c, created["id"], created["token"], ep)
    assert final["finished"] and final["legal"] == []
    assert final["done"] == [[t.agent, t.step] for t in ep.turns]
    # the log: every turn, timestamps increasing, the text-free steps
    log = c.get(f"/api/sessions/{created['id']}/log", headers=auth(created["token"])).json()
    assert [(t["agent"], t["step"]) for t in log["turns"]] == [(t.agent, t.step) for t in ep.turns]
    ts = [t["ts"] for t in log["turns"]]
    assert ts == sorted(ts) and log["finished"]
    # the database holds the same, committed
    raw = sqlite3.connect(svc.store.path)
    rows = raw.execute(
        "SELECT idx, agent, step FROM turns WHERE session_id = ? ORDER BY idx", (created["id"],)
    ).fetchall()
    assert rows == [(t.t, t.agent, t.step) for t in ep.turns]
    assert raw.execute("SELECT finished FROM sessions").fetchone()[0] is not None
    # finished: refused, nothing changes
    r = c.post(
        f"/api/sessions/{created['id']}/human",
        json={"step": ep.turns[0].step},
        headers=auth(created["token"]),
    )
    assert r.status_code == 409 and r.json() == {"error": "the session is finished"}
    assert len(svc.store.turns(created["id"])) == len(ep.turns)


def test_every_error_is_a_4xx_that_changes_nothing(domain, tmp_path):
    svc, c = make(domain, tmp_path / "db" / "sessions.db")
    r = c.post("/api/sessions", json={"goal": GOAL, "seed": 0, "participant": "p0"}).json()
    sid, tok = r["id"], r["token"]
    legal = r["state"]["legal"]
    other = c.post("/api/sessions", json={"seed": 1, "participant": "p1"}).json()

    def snapshot():
        return c.get(f"/api/sessions/{sid}", headers=auth(tok)).json(), [
            (t.idx, t.agent, t.step) for t in svc.store.turns(sid)
        ]

    before = snapshot()
    url = f"/api/sessions/{sid}/human"
    cases = [
        (c.post(url, json={"step": "(fly away)"}, headers=auth(tok)), 400, "unknown step"),
        (c.post(url, json={"step": "(pour yogurt glass)"}, headers=auth(tok)), 409, "not legal"),
        (c.post(url, json={"step": legal[0]}), 401, "missing token"),
        (c.post(url, json={"step": legal[0]}, headers=auth("0" * 32)), 403, "no session"),
        (c.post(url, json={"step": legal[0]}, headers=auth(other["token"])), 403, "no session"),
        (c.post(url, json={"step": legal[0]}, headers={"Authorization": tok}), 401, "missing"),
        (c.get(f"/api/sessions/{sid}"), 401, "missing token"),
        (c.get(f"/api/sessions/{sid}", headers=auth(other["token"])), 403, "no session"),
        (c.get(f"/api/sessions/{sid}/log", headers=auth(other["token"])), 403, "no session"),
        (c.get("/api/sessions/nope", headers=auth(tok)), 403, "no session"),
        (
            c.post(url, content=b"{not json", headers={**auth(tok), "content-type": "x"}),
            400,
            "malformed JSON",
        ),
        (c.post(url, content=b"\xff\xfe", headers=auth(tok)), 400, "malformed JSON"),
        (c.post(url, json=[1, 2], headers=auth(tok)), 400, "expected a JSON object"),
        (c.post(url, json={"step": legal[0], "text": "x"}, headers=auth(tok)), 400, "exactly one"),
        (c.post(url, json={}, headers=auth(tok)), 400, "exactly one"),
        (c.post(url, json={"step": 3}, headers=auth(tok)), 400, "expected a string"),
        (c.post(url, json={"text": ""}, headers=auth(tok)), 400, "non-empty"),
        (c.post(url, json={"text": "x" * 501}, headers=auth(tok)), 400, "at most 500"),
        (c.post(url, json={"stepp": legal[0]}, headers=auth(tok)), 400, "unknown field"),
        (
            c.post(url, content=b'{"text": "' + b"a" * 70_000 + b'"}', headers=auth(tok)),
            413,
            "over 65536 bytes",
        ),
        (c.post("/api/sessions", json={"participant": "../etc"}), 400, "participant"),
        (c.post("/api/sessions", json={"participant": "p", "method": "cdpp"}), 400, "method"),
        (c.post("/api/sessions", json={"participant": "p", "goal": "Pizza"}), 400, "goal"),
        (c.post("/api/sessions", json={"participant": "p", "seed": -1}), 400, "seed"),
        (c.post("/api/sessions", json={"participant": "p", "seed": True}), 400, "seed"),
        (c.post("/api/sessions", json={"participant": "p", "x": 1}), 400, "unknown field"),
        (c.post(f"/api/sessions/{sid}/answers", json={"answers": {}}, headers=auth(tok)), 404, ""),
        (c.get("/api/nothing"), 404, ""),
        (c.delete(f"/api/sessions/{sid}", headers=auth(tok)), 405, ""),
    ]
    for i, (resp, status, text) in enumerate(cases):
        assert resp.status_code == status, (i, resp.status_code, resp.text)
        body = resp.json()
        assert set(body) == {"error"} and text in body["error"], (i, body)

    # refused sessions left no participant behind
    raw = sqlite3.connect(svc.store.path)
    assert raw.execute("SELECT name FROM participants ORDER BY idx").fetchall() == [
        ("p0",),
        ("p1",),
    ]
    raw.close()

    # streamed (chunked) bodies are bounded too
    def chunks():
        for _ in range(100):
            yield b" " * 1024

    resp = c.post(url, content=chunks(), headers=auth(tok))
    assert resp.status_code == 413
    assert snapshot() == before
    # an unclear text changes nothing and offers its top 3
    r = c.post(url, json={"text": "hmm, the thing"}, headers=auth(tok)).json()
    assert r["parsed"] is None and r["robot"] is None and len(r["candidates"]) == 3
    assert all(set(x) == {"step", "score"} and x["step"] in legal for x in r["candidates"])
    assert snapshot() == before
    # not the human's turn (only reachable between a step and the robot's reply)
    live = svc._live[sid]
    live.game.observe(legal[0])
    resp = c.post(url, json={"step": legal[1]}, headers=auth(tok))
    assert resp.status_code == 409 and "not the human's turn" in resp.json()["error"]


def test_text_is_matched_and_stored(domain, tmp_path):
    svc, c = make(domain, tmp_path / "db" / "sessions.db")
    r = c.post("/api/sessions", json={"goal": GOAL, "participant": "p0"}).json()
    resp = c.post(
        f"/api/sessions/{r['id']}/human",
        json={"text": "I'll gather the yogurt"},
        headers=auth(r["token"]),
    ).json()
    assert resp["parsed"] == "(gather yogurt)" and resp["robot"]["step"]
    assert resp["candidates"][0]["step"] == "(gather yogurt)"
    t = svc.store.turns(r["id"])[0]
    assert (t.agent, t.step, t.text) == ("human", "(gather yogurt)", "I'll gather the yogurt")


STUDY = """
name: t
methods: [cdp, passive]
goals: [Plain Parfait, Fruit Oatmeal]
goals_per_participant: 1
seed: 3
consent: Cook with a robot; you may stop at any time.
questionnaire:
  scale: 5
  items:
    - {id: understood, text: "The robot understood what I was making."}
"""


def test_a_study_assigns_hides_internals_and_stores_answers(domain, tmp_path):
    p = tmp_path / "study.yaml"
    p.write_text(STUDY)
    study = load_study(p, list(domain.methods), list(domain.goals))
    svc, c = make(domain, tmp_path / "db" / "sessions.db", study)
    info = c.get("/api/info").json()
    assert info["study"]["consent"].startswith("Cook") and "goals" not in info
    assert c.post("/api/sessions", json={"participant": "a", "method": "cdp"}).status_code == 400
    plan = {name: study.episodes(i) for i, name in enumerate(["a", "b"])}
    for name in ("a", "b"):
        for k, (method, goal) in enumerate(plan[name]):
            r = c.post("/api/sessions", json={"participant": name})
            assert r.status_code == 200, r.text
            s = r.json()["state"]
            assert "internals" not in s and s["goal"] == goal
            row = svc.store.session(r.json()["id"])
            assert (row.method, row.goal, row.seed, row.episode) == (method, goal, 3, k)
            ep = eval_episode(domain, method, goal, trial=row.trial, seed=3)
            final = play_like(c, r.json()["id"], r.json()["token"], ep)
            assert final["finished"] and final["questionnaire"] is True
            for t in svc.store.turns(r.json()["id"]):
                if t.agent == "robot":  # the participant's why names no belief
                    assert "likely" not in (final["robot_last"] or {}).get("why", "")
            url, tok = f"/api/sessions/{r.json()['id']}/answers", r.json()["token"]
            bad = c.post(url, json={"answers": {"understood": 9}}, headers=auth(tok))
            assert bad.status_code == 400
            assert c.post(url, json={"answers": {"x": 1}}, headers=auth(tok)).status_code == 400
            ok = c.post(url, json={"answers": {"understood": 4}}, headers=auth(tok))
            assert ok.status_code == 200
            again = c.post(url, json={"answers": {"understood": 5}}, headers=auth(tok))
            assert again.status_code == 409
            assert svc.store.answers(r.json()["id"]) == {"understood": 4}
        done = c.post("/api/sessions", json={"participant": name})
        assert done.status_code == 409 and "all 2 episodes" in done.json()["error"]
    # the Latin square: a and b play the methods in opposite orders
    assert [m for m, _ in plan["a"]] == ["cdp", "passive"]
    assert [m for m, _ in plan["b"]] == ["passive", "cdp"]


def test_a_new_server_resumes_an_open_session(domain, tmp_path):
    db = tmp_path / "db" / "sessions.db"
    ep = eval_episode(domain, "cdp", GOAL)
    svc, c = make(domain, db)
    r = c.post("/api/sessions", json={"goal": GOAL, "participant": "p0"}).json()
    half = ep.turns[:6]
    for i in range(0, len(half), 2):
        c.post(
            f"/api/sessions/{r['id']}/human",
            json={"step": half[i].step},
            headers=auth(r["token"]),
        )
    svc.store.close()
    svc2, c2 = make(domain, db)  # a restart: nothing in memory
    s = c2.get(f"/api/sessions/{r['id']}", headers=auth(r["token"])).json()
    assert s["done"] == [[t.agent, t.step] for t in half]
    assert s["robot_last"]["step"] == half[-1].step
    rest = type(ep)(ep.goal, ep.method, ep.trial, ep.goal_steps, ep.turns[6:])
    final = play_like(c2, r["id"], r["token"], rest)
    assert final["finished"] and final["done"] == [[t.agent, t.step] for t in ep.turns]


def test_robot_stack_sees_internals_without_a_study(domain, tmp_path):
    _, c = make(domain, tmp_path / "db" / "sessions.db")
    r = c.post("/api/sessions", json={"goal": GOAL, "participant": "p0"}).json()
    legal = r["state"]["legal"]
    resp = c.post(
        f"/api/sessions/{r['id']}/human", json={"step": legal[0]}, headers=auth(r["token"])
    ).json()
    inside = resp["state"]["internals"]
    assert {"belief_top", "M", "is_cdp", "terms"} <= set(inside)
    assert json.dumps(inside)  # plain JSON
    page = c.get("/")
    assert page.status_code == 200 and '<script src="/app.js">' in page.text
    assert "http" not in c.get("/app.js").text.replace("http://127.0.0.1", "")  # no CDN


@pytest.fixture(scope="module")
def hideseek(root):
    from cdp_symbolic.serve.game import load_domain

    return load_domain(root / "domains" / "hide_and_seek" / "small-dense-room")


HS_STUDY = """
methods: [cdp, min-distance]
consent: You will hide from a robot.
"""


def test_hide_and_seek_over_the_api(hideseek, tmp_path):
    import numpy as np

    p = tmp_path / "study.yaml"
    p.write_text(HS_STUDY)
    study = load_study(p, list(hideseek.methods), list(hideseek.goals))
    store = open_store(tmp_path / "db" / "sessions.db", {"domain": "hs"})
    svc = Service(hideseek, store, method="cdp", options=None, study=study)
    c = TestClient(build_app(svc))
    r = c.post("/api/sessions", json={"participant": "h0"}).json()
    sid, tok = r["id"], r["token"]
    s = r["state"]
    assert CONTRACT <= set(s) and s["agent"] == "hider" and s["turn"] == "human"
    assert set(s["view"]) >= {"rows", "cols", "hider", "visible", "seeker"}
    assert "internals" not in s and "belief" not in json.dumps(s)
    url = f"/api/sessions/{sid}/human"
    walls = sorted({"N", "NE", "E", "SE", "S", "SW", "W", "NW"} - set(s["legal"]))
    if walls:
        resp = c.post(url, json={"step": walls[0]}, headers=auth(tok))
        assert resp.status_code == 409 and "not legal" in resp.json()["error"]
    assert c.post(url, json={"step": "(jump)"}, headers=auth(tok)).status_code == 400
    assert svc.store.turns(sid) == []
    move = s["legal"][0]
    word = {"N": "north", "S": "south", "E": "east", "W": "west", "stay": "stay"}.get(move)
    body = {"text": f"I'll go {word}"} if word else {"step": move.lower()}
    resp = c.post(url, json=body, headers=auth(tok)).json()
    assert (
        resp["parsed"] == move
        and resp["robot"]["why"] == f"The seeker moves {resp['robot']['step']}."
    )
    rng = np.random.default_rng(1)
    state = resp["state"]
    for _ in range(200):
        if state["finished"]:
            break
        step = state["legal"][int(rng.integers(len(state["legal"])))]
        state = c.post(url, json={"step": step}, headers=auth(tok)).json()["state"]
    assert state["finished"]
    rows = svc.store.turns(sid)
    assert [[t.agent, t.step] for t in rows] == state["done"]
    # the Latin square: the second participant starts with the other seeker
    r2 = c.post("/api/sessions", json={"participant": "h1"}).json()
    assert svc.store.session(r2["id"]).method == "min-distance"
    # a restarted service rebuilds it exactly
    store.close()
    svc2 = Service(
        hideseek,
        open_store(tmp_path / "db" / "sessions.db", {"domain": "hs"}),
        method="cdp",
        options=None,
        study=study,
    )
    again = TestClient(build_app(svc2)).get(f"/api/sessions/{sid}", headers=auth(tok)).json()
    assert again["done"] == state["done"] and again["finished"]
    # exported as cdp eval's hide-and-seek record, rebuilt from the stored moves
    from cdp_symbolic.serve.export import export_hideseek_files, read_db

    meta, sessions = read_db(tmp_path / "db" / "sessions.db")
    files = export_hideseek_files(hideseek.loaded, meta, sessions)
    (line,) = [json.loads(x) for x in files["episodes.jsonl"].splitlines()]
    hider = [s for a, s in state["done"] if a == "hider"]
    assert line["session"] == sid and line["method"] == "cdp" and len(line["trace"]) == len(hider)
    assert {"caught", "steps", "sightings", "start"} <= set(line)


def test_a_stored_session_that_does_not_replay_is_a_409(domain, tmp_path):
    db = tmp_path / "db" / "sessions.db"
    svc, c = make(domain, db)
    r = c.post("/api/sessions", json={"goal": GOAL, "participant": "p0"}).json()
    legal = r["state"]["legal"]
    c.post(f"/api/sessions/{r['id']}/human", json={"step": legal[0]}, headers=auth(r["token"]))
    svc.store.close()
    raw = sqlite3.connect(db)
    raw.execute("UPDATE turns SET step = '(pour yogurt glass)' WHERE idx = 1")
    raw.commit()
    raw.close()
    _, c2 = make(domain, db)
    resp = c2.get(f"/api/sessions/{r['id']}", headers=auth(r["token"]))
    assert resp.status_code == 409 and "does not replay" in resp.json()["error"]
