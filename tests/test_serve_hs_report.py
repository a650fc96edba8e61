"""``cdp sessions report`` on a hide-and-seek export (a small real database made
through the service): time to catch per seeker as ``cdp eval``'s hide-and-seek
results, paired with the first method by participant and episode draw, checked
against the numbers computed by hand from the exported records."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("fastapi")
pytest.importorskip("rapidfuzz")
pytest.importorskip("httpx")

from fastapi.testclient import TestClient  # noqa: E402

from cdp_symbolic.serve.app import build_app  # noqa: E402
from cdp_symbolic.serve.export import export_hideseek_files, read_db, report_files  # noqa: E402
from cdp_symbolic.serve.service import Service  # noqa: E402
from cdp_symbolic.serve.store import open_store  # noqa: E402
from cdp_symbolic.serve.study import load_study  # noqa: E402

STUDY = """
methods: [cdp, min-distance]
consent: You will hide from a robot.
questionnaire:
  items:
    - {id: clever, text: "The seeker was clever."}
"""


def test_hide_and_seek_report_from_a_real_database(root, tmp_path) -> None:
    from cdp_symbolic.serve.game import load_domain

    map_dir = root / "domains" / "hide_and_seek" / "small-dense-room"
    hs = load_domain(map_dir)
    (tmp_path / "study.yaml").write_text(STUDY)
    study = load_study(tmp_path / "study.yaml", list(hs.methods), list(hs.goals))
    db = tmp_path / "db" / "sessions.db"
    svc = Service(
        hs, open_store(db, {"domain": str(map_dir)}), method="cdp", options=None, study=study
    )
    c = TestClient(build_app(svc))
    rng = np.random.default_rng(7)
    for who in ("h0", "h1", "h2"):
        for _ in range(2):  # both seekers, in the Latin square's order
            r = c.post("/api/sessions", json={"participant": who}).json()
            head = {"Authorization": f"Bearer {r['token']}"}
            state = r["state"]
            for _ in range(500):
                if state["finished"]:
                    break
                step = state["legal"][int(rng.integers(len(state["legal"])))]
                url = f"/api/sessions/{r['id']}/human"
                state = c.post(url, json={"step": step}, headers=head).json()["state"]
            assert state["finished"]
            ans = {"answers": {"clever": int(rng.integers(1, 6))}}
            assert c.post(f"/api/sessions/{r['id']}/answers", json=ans, headers=head).is_success
    # an unfinished session is exported as a session, not an episode
    c.post("/api/sessions", json={"participant": "h3"})
    svc.store.close()

    meta, sessions = read_db(db)
    export = tmp_path / "export"
    export.mkdir()
    for name, text in export_hideseek_files(hs.loaded, meta, sessions).items():
        (export / name).write_text(text)
    lines = [json.loads(x) for x in (export / "episodes.jsonl").read_text().splitlines()]
    assert len(lines) == 6
    files = report_files(export)
    assert set(files) == {"results.json", "results.md", "results.png"}
    res = json.loads(files["results.json"])
    assert list(res["methods"]) == ["cdp", "min-distance"]
    for m, r in res["methods"].items():
        steps = [d["steps"] for d in lines if d["method"] == m]
        n = len(steps)
        mean = sum(steps) / n
        se = math.sqrt(sum((x - mean) ** 2 for x in steps) / (n - 1) / n)
        assert r["episodes"] == n == 3
        assert r["caught"] == sum(d["caught"] for d in lines if d["method"] == m)
        assert r["time_to_catch"]["mean"] == pytest.approx(mean, abs=1e-6)
        assert r["time_to_catch"]["se"] == pytest.approx(se, abs=1e-6)
    # paired by participant (and draw): min-distance minus cdp, one pair per participant
    by = {(d["participant"], d["method"]): d["steps"] for d in lines}
    diffs = [by[(p, "min-distance")] - by[(p, "cdp")] for p in ("h0", "h1", "h2")]
    pr = res["paired"]
    assert pr["baseline"] == "cdp"
    cell = pr["methods"]["min-distance"]["time_to_catch"]
    assert pr["methods"]["min-distance"]["episodes"] == 3 and cell["n_clusters"] == 3
    assert cell["mean"] == pytest.approx(sum(diffs) / 3, abs=1e-6)
    # exact sign flips over 3 participants: p = (flips at least as extreme) / 8
    stat = abs(sum(diffs))
    hits = sum(
        abs(sum(s * d for s, d in zip(signs, diffs, strict=True))) >= stat - 1e-9
        for signs in np.array(np.meshgrid(*[[-1, 1]] * 3)).T.reshape(-1, 3)
    )
    assert cell["p"] == pytest.approx(hits / 8, abs=1e-6)
    q = res["questionnaire"]
    for m in ("cdp", "min-distance"):
        assert q[m]["clever"]["n"] == 3
    md = files["results.md"]
    assert "time to catch" in md and "Paired against cdp" in md and "clever" in md
    # the command writes the same files
    out = tmp_path / "report"
    cmd = [sys.executable, "-m", "cdp_symbolic.cli", "sessions", "report", str(export)]
    subprocess.run([*cmd, "--out", str(out)], check=True, capture_output=True, cwd=root)
    assert (out / "results.json").read_text() == files["results.json"]
