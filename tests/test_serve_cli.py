"""cdp sessions export / report and cdp dataset --from-sessions from a database played
through the API; cdp serve's argument errors and its missing-extra line."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("fastapi")
pytest.importorskip("rapidfuzz")

from fastapi.testclient import TestClient  # noqa: E402

from cdp_symbolic.cli import _run  # noqa: E402
from cdp_symbolic.evaluation.options import EvalOptions  # noqa: E402
from cdp_symbolic.serve.app import build_app  # noqa: E402
from cdp_symbolic.serve.client import goal_follower  # noqa: E402
from cdp_symbolic.serve.game import collab_domain  # noqa: E402
from cdp_symbolic.serve.service import Service  # noqa: E402
from cdp_symbolic.serve.store import open_store  # noqa: E402
from cdp_symbolic.serve.study import load_study  # noqa: E402

STUDY = """
name: pilot
methods: [cdp, passive]
goals: [Chair, Stool]
goals_per_participant: 1
consent: You will build furniture with a robot.
questionnaire:
  items:
    - {id: helpful, text: "The robot helped."}
"""


def _out(capsys, argv):
    code = _run(argv, None)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


@pytest.fixture(scope="module")
def played(furniture, root, tmp_path_factory):
    """A study database: 4 participants x 2 methods on furniture, a goal-following
    person, questionnaires answered (helpful = 5 under cdp, 2 under passive)."""
    tmp = tmp_path_factory.mktemp("played")
    (tmp / "study.yaml").write_text(STUDY)
    domain_dir = root / "domains" / "furniture"
    domain = collab_domain(furniture, domain_dir)
    study = load_study(tmp / "study.yaml", list(domain.methods), list(domain.goals))
    db = tmp / "db" / "sessions.db"
    store = open_store(db, {"domain": str(domain_dir.resolve()), "epsilon": "0.0"})
    svc = Service(domain, store, method="cdp", options=EvalOptions(), study=study)
    c = TestClient(build_app(svc))
    for p in range(4):
        for _ in range(2):
            r = c.post("/api/sessions", json={"participant": f"P{p}"}).json()
            h = {"Authorization": f"Bearer {r['token']}"}
            choose = goal_follower(furniture.bank, r["state"]["goal"])
            state = r["state"]
            while not state["finished"]:
                state = c.post(
                    f"/api/sessions/{r['id']}/human", json={"step": choose(state)}, headers=h
                ).json()["state"]
            method = svc.store.session(r["id"]).method
            c.post(
                f"/api/sessions/{r['id']}/answers",
                json={"answers": {"helpful": 5 if method == "cdp" else 2}},
                headers=h,
            )
    c.post("/api/sessions", json={"participant": "P9"})  # one left open
    store.close()
    return db


def test_export_report_and_dataset(capsys, played, tmp_path, root):
    code, out, err = _out(capsys, ["sessions", "export", str(played), "--out", str(tmp_path / "x")])
    assert code == 0, err
    assert "9 session(s), 8 finished collaborative episode(s)" in out
    lines = [json.loads(x) for x in (tmp_path / "x" / "episodes.jsonl").read_text().splitlines()]
    assert len(lines) == 8 and {d["method"] for d in lines} == {"cdp", "passive"}
    assert {d["participant"] for d in lines} == {"P0", "P1", "P2", "P3"}
    assert {"goal", "method", "trial", "goal_steps", "turns"} <= set(lines[0])
    answers = (tmp_path / "x" / "answers.jsonl").read_text().splitlines()
    assert len(answers) == 8
    marker = json.loads((tmp_path / "x" / ".cdp-output.json").read_text())
    assert marker["command"] == "sessions"

    code, out, err = _out(
        capsys, ["sessions", "report", str(tmp_path / "x"), "--out", str(tmp_path / "r")]
    )
    assert code == 0, err
    res = json.loads((tmp_path / "r" / "results.json").read_text())
    assert res["methods"]["cdp"]["episodes"] == 4 and res["methods"]["passive"]["episodes"] == 4
    assert res["paired"]["baseline"] == "cdp"
    assert res["paired"]["methods"]["passive"]["episodes"] == 4  # by participant and goal
    assert res["questionnaire"]["cdp"]["helpful"]["mean"] == 5.0
    assert res["questionnaire"]["passive"]["helpful"]["mean"] == 2.0
    noise = res["human_noise"]
    assert noise["epsilon"] == 0.0 and noise["ci95"][0] == 0.0 and 0 < noise["ci95"][1] < 1
    md = (tmp_path / "r" / "results.md").read_text()
    assert "Human noise ε" in md and "Paired against cdp" in md
    assert (tmp_path / "r" / "results.png").read_bytes()[:4] == b"\x89PNG"

    data = tmp_path / "d"
    code, out, err = _out(
        capsys,
        [
            "dataset",
            str(root / "domains" / "furniture"),
            "--from-sessions",
            str(tmp_path / "x"),
            "--out",
            str(data),
        ],
    )
    assert code == 0, err
    from cdp_symbolic.compiler.pipeline import load
    from cdp_symbolic.learning.io import read_card, read_split
    from cdp_symbolic.learning.joint import replay_posteriors

    dom = load(root / "domains" / "furniture", parse_up=False)
    card = read_card(data)
    assert card["counts"]["train"] + card["counts"]["val"] == 8
    n = 0
    for split in ("train", "val"):
        for line in (data / f"{split}.jsonl").read_text().splitlines():
            rec = json.loads(line)
            steps, rows = replay_posteriors(dom.task, dom.bank, [tuple(t) for t in rec["turns"]])
            assert rec["steps"] == steps and rec["participant"].startswith("P")
            assert np.allclose(np.array(rec["posteriors"]), rows, atol=1e-7)
            n += 1
        read_split(data, split)  # the training readers take it
    assert n == 8


def test_bad_inputs_are_one_line(capsys, played, tmp_path):
    bad = tmp_path / "nota.db"
    bad.write_text("hello")
    empty = tmp_path / "empty"
    empty.mkdir()
    for argv, found in [
        (["sessions", "export", str(bad), "--out", str(tmp_path / "o")], "not a sessions"),
        (
            ["sessions", "export", str(tmp_path / "none.db"), "--out", str(tmp_path / "o")],
            "no file",
        ),
        (["sessions", "report", str(empty), "--out", str(tmp_path / "o")], "export.json"),
        (["sessions", "report", str(empty), "--out", str(empty / "o")], "the input"),
        (["sessions", "export", str(played), "--out", str(played.parent)], "input"),
        (["serve", "domains/furniture", "--port", "70000"], "--port"),
        (["serve", "domains/furniture", "--epsilon", "2"], "--epsilon"),
    ]:
        code, out, err = _out(capsys, argv)
        assert code == 2 and found in err and err.count("\n") == 1, (argv, err)
        assert "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_a_missing_extra_names_it(monkeypatch):
    import importlib.util

    from cdp_symbolic.commands.serve import require_extra
    from cdp_symbolic.errors import CdpInputError

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda n, *a: None if n == "uvicorn" else real(n, *a)
    )
    with pytest.raises(CdpInputError) as err:
        require_extra()
    assert "uvicorn" in str(err.value) and "cdp_symbolic[serve]" in str(err.value)


def test_the_core_imports_no_web_framework():
    import subprocess
    import sys

    code = (
        "import sys, cdp_symbolic.serve.export, cdp_symbolic.serve.service, "
        "cdp_symbolic.commands.serve, cdp_symbolic.commands.sessions;"
        "print(any(m in sys.modules for m in ('fastapi', 'uvicorn', 'starlette')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
