"""Play one episode of a running ``cdp serve`` over HTTP (docs/live.md).

    cdp serve domains/kitchen &            # http://127.0.0.1:8765
    python examples/play_http.py "Plain Parfait"

The human's side picks the first legal step each turn (a robot stack would send what
its perception saw, or a speech-to-text line as {"text": ...}); the robot replies in
the same response. Needs httpx (the serve extra).
"""

import sys

import httpx

base = sys.argv[2] if len(sys.argv) > 2 else "http://127.0.0.1:8765"
goal = sys.argv[1] if len(sys.argv) > 1 else None
with httpx.Client(base_url=base, timeout=60) as http:
    r = http.post(
        "/api/sessions", json={"method": "cdp", "goal": goal, "seed": 0, "participant": "example"}
    )
    r.raise_for_status()
    session = r.json()
    auth = {"Authorization": f"Bearer {session['token']}"}
    state = session["state"]
    while not state["finished"]:
        step = state["legal"][0]
        reply = http.post(f"/api/sessions/{session['id']}/human", json={"step": step}, headers=auth)
        if reply.status_code != 200:
            sys.exit(f"refused: {reply.json()['error']}")
        body = reply.json()
        robot = body["robot"]
        print(f"you: {body['parsed']:<32} robot: {robot['step'] if robot else '-'}")
        state = body["state"]
    log = http.get(f"/api/sessions/{session['id']}/log", headers=auth).json()
    print(f"finished after {len(log['turns'])} turns")
