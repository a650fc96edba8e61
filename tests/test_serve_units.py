"""cdp serve's parts that need no web server: text matching, studies, the store, the
export (against cdp eval's own episodes) and the human-noise fit (against brute force)."""

from __future__ import annotations

import json
import math
import sqlite3
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.serve.export import export_files, fit_epsilon, loglik, read_db, report_files
from cdp_symbolic.serve.store import Store, open_store
from cdp_symbolic.serve.study import latin_row, load_study
from cdp_symbolic.serve.text import THRESHOLD, Aliases, load_aliases, match

pytest.importorskip("rapidfuzz")

LEGAL = [
    "(gather oats)",
    "(gather salt)",
    "(gather oil)",
    "(gather measuring_cup)",
    "(cook oats)",
    "(gather chocolate_chips)",
]


# -- text -------------------------------------------------------------------------------


def test_text_takes_clear_sentences_and_asks_otherwise():
    assert match("gather the oats", LEGAL).step == "(gather oats)"
    assert match("I'll gather ots now", LEGAL).step == "(gather oats)"  # a typo
    assert match("get the measuring cup", LEGAL).step == "(gather measuring_cup)"
    # ambiguous or unclear: nothing taken, the top 3 offered, best first
    for text in ("oats", "I'll get the oats", "hmm", "the"):
        m = match(text, LEGAL)
        assert m.step is None, text
        assert len(m.candidates) == 3
        assert [v for _, v in m.candidates] == sorted((v for _, v in m.candidates), reverse=True)
    assert match("oats", LEGAL).candidates[0][0] in ("(cook oats)", "(gather oats)")


def test_aliases_turn_an_unclear_sentence_into_a_step(tmp_path):
    (tmp_path / "aliases.yaml").write_text(
        "actions:\n  gather: [get, grab]\nobjects:\n  chocolate_chips: [chocolate]\n"
        "steps:\n  '(cook oats)': [make the porridge]\nlabels:\n  in-storage: Shelf\n"
    )
    al = load_aliases(tmp_path)
    assert al.actions == {"gather": ("get", "grab")}
    assert al.labels == {"in-storage": "Shelf"}
    assert match("I'll get the oats", LEGAL, al).step == "(gather oats)"
    assert match("grab the chocolate", LEGAL, al).step == "(gather chocolate_chips)"
    assert match("let me make the porridge", LEGAL, al).step == "(cook oats)"
    assert match("I'll get the oats", LEGAL).step is None  # without them: asks
    assert load_aliases(tmp_path / "nowhere") == Aliases()


@pytest.mark.parametrize(
    "text, found",
    [
        ("actions: [get]\n", "expected a mapping for actions"),
        ("verbs: {}\n", "unknown key 'verbs'"),
        ("actions:\n  gather: get\n", "expected a list"),
        ("objects:\n  oats: [[x]]\n", "expected an alias"),
    ],
)
def test_bad_aliases_file_is_located(tmp_path, text, found):
    (tmp_path / "aliases.yaml").write_text(text)
    with pytest.raises(CdpInputError) as err:
        load_aliases(tmp_path)
    assert found in str(err.value) and "aliases.yaml:" in str(err.value)


def test_threshold_is_stated_and_never_silent():
    # a text whose best score is below the threshold is never taken
    for text in ("cook", "salt oil", "measuring"):
        m = match(text, LEGAL)
        if m.candidates[0][1] < THRESHOLD:
            assert m.step is None
    with pytest.raises(CdpInputError):
        match("x" * 501, LEGAL)


# -- studies ----------------------------------------------------------------------------


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_latin_square_is_balanced(n):
    items = [chr(97 + i) for i in range(n)]
    rows = [latin_row(items, p) for p in range(n if n % 2 == 0 else 2 * n)]
    for row in rows:
        assert sorted(row) == items
    for pos in range(n):  # every item in every position equally often
        counts = Counter(r[pos] for r in rows)
        assert len(set(counts.values())) == 1 and set(counts) == set(items)
    pairs = Counter((r[i], r[i + 1]) for r in rows for i in range(n - 1))
    assert len(pairs) == n * (n - 1) and len(set(pairs.values())) == 1  # carry-over


STUDY = """
name: pilot
methods: [cdp, passive, recursive-bayes]
goals: [Plain Oatmeal, Fruit Oatmeal, Plain Parfait]
goals_per_participant: 2
seed: 7
consent: |
  You will cook with a robot.
questionnaire:
  scale: 7
  items:
    - {id: understood, text: "The robot understood me."}
    - {id: helpful, text: "The robot helped."}
"""


def test_study_file_assigns_episodes(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text(STUDY)
    goals = ["Plain Oatmeal", "Fruit Oatmeal", "Plain Parfait", "Pasta Salad"]
    s = load_study(p, ["cdp", "passive", "recursive-bayes", "oracle"], goals)
    assert s.scale == 7 and [i.id for i in s.items] == ["understood", "helpful"]
    assert not s.show_internals and s.seed == 7
    e0 = s.episodes(0)
    assert e0 == [(m, g) for m in latin_row(s.methods, 0) for g in s.goals[:2]]
    assert s.episodes(1)[0][1] == "Plain Parfait"  # goals rotate over participants
    assert "belief" not in json.dumps(s.public()) and "goals" not in s.public()


@pytest.mark.parametrize(
    "edit, found",
    [
        (("methods: [cdp, passive, recursive-bayes]", "methods: [cdp, pasive]"), "unknown method"),
        (("goals_per_participant: 2", "goals_per_participant: 9"), "goals_per_participant"),
        (("scale: 7", "scale: 70"), "scale"),
        (("seed: 7", "seed: 7\ncolour: red"), "unknown key 'colour'"),
        (("consent: |\n  You will cook with a robot.\n", ""), "needs 'consent'"),
        (("{id: helpful", "{id: understood"), "used twice"),
    ],
)
def test_bad_study_file_is_located(tmp_path, edit, found):
    p = tmp_path / "s.yaml"
    p.write_text(STUDY.replace(*edit))
    with pytest.raises(CdpInputError) as err:
        load_study(
            p,
            ["cdp", "passive", "recursive-bayes"],
            ["Plain Oatmeal", "Fruit Oatmeal", "Plain Parfait"],
        )
    assert found in str(err.value) and "s.yaml" in str(err.value)


# -- the store --------------------------------------------------------------------------


def test_store_schema_tokens_and_turns(tmp_path):
    db = tmp_path / "x" / "sessions.db"
    st = open_store(db, {"domain": "/d"})
    marker = json.loads((db.parent / ".cdp-output.json").read_text())
    assert marker["files"] == ["sessions.db", "sessions.db-shm", "sessions.db-wal"]
    assert marker["command"] == "python-api"
    raw = sqlite3.connect(db)
    assert raw.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert raw.execute("PRAGMA user_version").fetchone()[0] == 1
    raw.close()
    st.participant_index("p1")
    row, token = st.create("p1", "collab", "k", "cdp", "G", 0, 0, 0)
    assert len(token) == 32 and int(token, 16) >= 0  # 128 bits, hex
    assert st.check_token(row.id, token)
    assert not st.check_token(row.id, token[:-1] + ("0" if token[-1] != "0" else "1"))
    assert not st.check_token("no-such-id", token)
    assert token not in db.read_bytes().decode("latin-1")  # only its sha256 is stored
    st.add_turns(row.id, 1, [("human", "(a)", "I do a", None, None)], False)
    st.add_turns(row.id, 2, [("robot", None, None, "passes", {"M": 1.0})], True)
    with pytest.raises(sqlite3.IntegrityError):  # a turn is never stored twice
        st.add_turns(row.id, 2, [("robot", "(b)", None, "", None)], False)
    assert [(t.idx, t.agent, t.step) for t in st.turns(row.id)] == [
        (1, "human", "(a)"),
        (2, "robot", None),
    ]
    assert st.session(row.id).finished is not None
    assert st.answer(row.id, {"q": 3}) and not st.answer(row.id, {"q": 4})
    st.close()
    # reopened: the same database; another domain is refused
    open_store(db, {"domain": "/d"}).close()
    with pytest.raises(CdpInputError, match="domain"):
        open_store(db, {"domain": "/other"})


def test_store_follows_the_output_rule(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep")
    with pytest.raises(CdpInputError, match="not written by cdp_symbolic"):
        open_store(tmp_path / "mine" / "sessions.db", {})
    assert sorted(p.name for p in (tmp_path / "mine").iterdir()) == ["notes.txt"]
    bad = tmp_path / "plain.db"
    bad.write_bytes(b"")
    with pytest.raises(CdpInputError):
        open_store(bad, {})
    other = tmp_path / "o"
    other.mkdir()
    sqlite3.connect(other / "sessions.db").execute("CREATE TABLE t(x)").connection.close()
    with pytest.raises(CdpInputError):
        Store(other / "sessions.db")  # not ours (no application id)
    with pytest.raises(CdpInputError):
        open_store("/proc/x/sessions.db", {})


# -- export: the same records as cdp eval's ---------------------------------------------


def _store_episodes(db: Path, episodes, domain_dir: str) -> None:
    st = open_store(db, {"domain": domain_dir, "epsilon": "0.0"})
    for ep in episodes:
        name = f"p{ep.trial}"
        assert st.participant_index(name) == ep.trial
        row, _ = st.create(name, "collab", "kitchen", ep.method, ep.goal, 0, ep.trial, 0)
        turns = [
            (
                t.agent,
                t.step,
                None,
                "why" if t.agent == "robot" else None,
                {"terms": t.terms, "considered": [list(c) for c in t.considered]}
                if t.agent == "robot"
                else None,
            )
            for t in ep.turns
        ]
        st.add_turns(row.id, 1, turns, True)
    st.close()


def test_export_equals_cdp_eval_episodes_and_report_pairs_by_participant(kitchen, tmp_path, root):
    from cdp_symbolic.evaluation.runner import Job, run_here

    g = kitchen.bank.index("Plain Parfait")
    jobs = [Job(m, g, t) for m in ("cdp", "passive") for t in range(3)]
    episodes = run_here(kitchen.task, kitchen.bank, jobs, seed=0)
    db = tmp_path / "db" / "sessions.db"
    _store_episodes(db, episodes, str(root / "domains" / "kitchen"))
    meta, sessions = read_db(db)
    files = export_files(kitchen, meta, sessions)
    lines = [json.loads(x) for x in files["episodes.jsonl"].splitlines()]
    assert len(lines) == len(episodes)
    for line, ep in zip(lines, episodes, strict=True):
        assert line.pop("participant") == f"p{ep.trial}" and line.pop("session")
        assert line == ep.to_json()
    steps = [json.loads(x) for x in files["human_steps.jsonl"].splitlines()]
    assert len(steps) == sum(1 for e in episodes for t in e.turns if t.agent == "human")
    assert all(s["pi"] > 0 for s in steps)  # the simulated human follows its goal
    out = tmp_path / "export"
    out.mkdir()
    for name, text in files.items():
        (out / name).write_text(text)
    rep = report_files(out)
    res = json.loads(rep["results.json"])
    assert set(res["methods"]) == {"cdp", "passive"}
    assert res["paired"]["methods"]["passive"]["episodes"] == 3  # one pair per participant
    assert res["human_noise"]["epsilon"] == 0.0  # a noiseless human
    assert rep["results.png"][:4] == b"\x89PNG"


# -- the human noise fit --------------------------------------------------------------


def test_fit_epsilon_is_the_maximum_likelihood_with_a_profile_interval():
    rng = np.random.default_rng(3)
    for trial in range(20):
        k = int(rng.integers(1, 30))
        n = rng.integers(1, 8, size=k)
        pi = np.where(rng.random(k) < 0.2, 0.0, rng.random(k))
        pi = np.minimum(pi, 1.0)
        fit = fit_epsilon(pi.tolist(), n.tolist())
        grid = np.linspace(0, 1, 20001)
        with np.errstate(divide="ignore"):
            ll = np.log((1 - grid[:, None]) * pi + grid[:, None] / n).sum(axis=1)
        assert math.isclose(ll[5000], loglik(grid[5000], pi, n.astype(float)))
        best = grid[int(np.argmax(ll))]
        assert abs(fit["epsilon"] - best) <= 1e-4 + 1e-9, trial
        inside = grid[2 * (ll.max() - ll) <= 3.841458820694124]
        assert (
            abs(fit["ci95"][0] - inside.min()) <= 1e-4
            and abs(fit["ci95"][1] - inside.max()) <= 1e-4
        )
    assert fit_epsilon([], [])["epsilon"] is None


def test_fit_epsilon_recovers_a_simulated_noise():
    rng = np.random.default_rng(0)
    eps, n = 0.3, 6
    pis, ns = [], []
    for _ in range(4000):  # a goal whose policy says step 0; uniform noise over n moves
        s = int(rng.integers(n)) if rng.random() < eps else 0
        pis.append(1.0 if s == 0 else 0.0)
        ns.append(n)
    fit = fit_epsilon(pis, ns)
    assert fit["ci95"][0] < eps < fit["ci95"][1]
    assert math.isclose(fit["epsilon"], eps, abs_tol=0.03)
