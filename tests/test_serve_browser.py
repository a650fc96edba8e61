"""A real browser on the real page: Playwright driving Debian's Chromium against real
``cdp serve`` processes on 127.0.0.1. A kitchen episode by clicks, a furniture episode by
typed sentences, a hide-and-seek episode by arrow keys; a screenshot; then the database
is checked to hold every turn.

It runs whenever playwright and /usr/bin/chromium are present (CI installs chromium
with apt-get; ``playwright install`` is never needed)."""

from __future__ import annotations

import os
import shutil
import sqlite3
from pathlib import Path

import pytest

pytest.importorskip("fastapi")
pytest.importorskip("uvicorn")
pytest.importorskip("rapidfuzz")
sync_api = pytest.importorskip("playwright.sync_api")

from cdp_symbolic.evaluation.runner import Job, run_here  # noqa: E402
from cdp_symbolic.serve.client import ServerProcess  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
]
pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="no /usr/bin/chromium")

MAPS = "hide_and_seek/small-dense-room"
STUDY = """
methods: [cdp, passive]
goals: [Stool]
consent: You will build a stool with a robot. You may stop at any time.
questionnaire:
  scale: 5
  items:
    - {id: understood, text: "The robot understood what I was building."}
    - {id: helpful, text: "The robot was helpful."}
"""


@pytest.fixture(scope="module")
def servers(root, tmp_path_factory):
    """One server per domain, started together (each loads its domain once)."""
    tmp = tmp_path_factory.mktemp("servers")
    procs = {
        name: ServerProcess(
            root / "domains" / name,
            tmp / name.replace("/", "-") / "sessions.db",
            log=tmp / f"{name.replace('/', '-')}.log",
        )
        for name in ("kitchen", "furniture", MAPS)
    }
    (tmp / "study.yaml").write_text(STUDY)
    procs["study"] = ServerProcess(
        root / "domains" / "furniture",
        tmp / "study" / "sessions.db",
        "--study",
        str(tmp / "study.yaml"),
        log=tmp / "study.log",
    )
    try:
        for p in procs.values():
            p.start()
        yield procs
    finally:
        for p in procs.values():
            p.stop()


@pytest.fixture(scope="module")
def page():
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        ctx = browser.new_context(viewport={"width": 1100, "height": 900})
        pg = ctx.new_page()
        pg.set_default_timeout(120_000)
        yield pg
        ctx.close()
        browser.close()


def stored(db: Path) -> list[tuple[str, int, str, str | None]]:
    raw = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        return raw.execute(
            "SELECT session_id, idx, agent, step FROM turns ORDER BY session_id, idx"
        ).fetchall()
    finally:
        raw.close()


def start(pg, base: str, participant: str, goal: str | None = None, method: str | None = None):
    pg.goto(base + "/")
    pg.evaluate("sessionStorage.clear()")
    pg.goto(base + "/")
    pg.wait_for_selector("#start-form", state="visible")
    pg.fill("#participant", participant)
    if goal is not None:
        pg.select_option("#goal", goal)
    if method is not None:
        pg.select_option("#method", method)
    pg.click("#start-btn")
    pg.wait_for_selector("#game", state="visible")


def wait_done(pg, n: int) -> None:
    pg.wait_for_function(
        "n => document.querySelectorAll('#done li').length >= n || !document.getElementById"
        "('finished').hidden",
        arg=n,
    )


def test_kitchen_episode_by_clicks(servers, page, kitchen, tmp_path):
    goal = "Plain Parfait"
    (ep,) = run_here(kitchen.task, kitchen.bank, [Job("cdp", kitchen.bank.index(goal), 0)], 0)
    turns = [(t.agent, t.step) for t in ep.turns]
    srv = servers["kitchen"]
    start(page, srv.base, "alice", goal=goal)
    assert page.inner_text("#goal-name") == goal
    assert "oats" in page.inner_text("[data-predicate='in-storage']")
    shot = None
    for k in range(0, len(turns), 2):
        page.click(f".step-btn[data-step='{turns[k][1]}']")
        wait_done(page, k + 2 if k + 1 < len(turns) else k + 1)
        if k + 1 < len(turns):
            assert page.inner_text("#robot-step") == turns[k + 1][1]
            assert page.inner_text("#robot-why").startswith("I ")
        if shot is None and k >= 4 and page.locator("#view .container").count() > 0:
            shot = tmp_path / "live-kitchen.png"
            page.screenshot(path=str(shot), full_page=True)
            assert shot.stat().st_size > 10_000
            if os.environ.get("CDP_SCREENSHOT_OUT"):  # how docs/live-kitchen.png is made
                shutil.copy(shot, os.environ["CDP_SCREENSHOT_OUT"])
    page.wait_for_selector("#finished", state="visible")
    assert shot is not None  # the containers were drawn
    items = page.locator("#done li").all_inner_texts()
    assert len(items) == len(turns)
    rows = stored(srv.db)
    assert [(a, s) for _, _, a, s in rows] == turns  # every turn, once, in order


def sentence(step: str) -> str:
    schema, *args = step.strip("()").split()
    return f"I'll {schema} the {' '.join(a.replace('_', ' ') for a in args)}"


def test_furniture_episode_by_typed_sentences(servers, page, furniture):
    goal = furniture.bank.names[0]
    (ep,) = run_here(furniture.task, furniture.bank, [Job("cdp", 0, 0)], 0)
    turns = [(t.agent, t.step) for t in ep.turns]
    srv = servers["furniture"]
    start(page, srv.base, "bob", goal=goal)
    # an unclear sentence: the page asks, offering three steps, and nothing is done
    page.fill("#say-input", "hmm, that thing")
    page.press("#say-input", "Enter")
    page.wait_for_function("() => document.body.dataset.busy === '0'")
    assert page.is_visible("#choices")
    assert page.locator(".choice-btn").count() == 3
    assert page.locator("#done li").count() == 0
    direct = 0
    for k in range(0, len(turns), 2):
        step = turns[k][1]
        page.fill("#say-input", sentence(step))
        page.press("#say-input", "Enter")
        page.wait_for_function("() => document.body.dataset.busy === '0'")
        if page.is_visible("#choices") and page.locator("#done li").count() == k:
            page.click(f".choice-btn[data-step='{step}']")  # the page asked: choose
        else:
            direct += 1
        wait_done(page, k + 2 if k + 1 < len(turns) else k + 1)
        if k + 1 < len(turns):
            assert page.inner_text("#robot-step") == turns[k + 1][1]
    page.wait_for_selector("#finished", state="visible")
    assert direct >= (len(turns) + 1) // 2 - 1, direct  # plain sentences are understood
    rows = stored(srv.db)
    assert [(a, s) for _, _, a, s in rows] == turns


KEYS = {
    "N": "ArrowUp",
    "S": "ArrowDown",
    "W": "ArrowLeft",
    "E": "ArrowRight",
    "NW": "Home",
    "NE": "PageUp",
    "SW": "End",
    "SE": "PageDown",
    "stay": " ",
}


def test_hide_and_seek_episode_by_keys(servers, page):
    import numpy as np

    srv = servers[MAPS]
    start(page, srv.base, "carol", method="cdp")
    assert page.is_visible("#grid") and not page.is_visible("#view")
    assert page.locator("#grid .cell.me").count() == 1
    rng = np.random.default_rng(0)
    n = 0
    for _ in range(200):  # bounded: the episode ends at its step cap
        state = page.evaluate("state")
        if state["finished"]:
            break
        assert state["view"]["kind"] == "hideseek" and "belief" not in str(state["view"])
        legal = state["legal"]
        move = legal[int(rng.integers(len(legal)))]
        page.focus("#grid")
        page.keyboard.press(KEYS[move])
        n += 2
        wait_done(page, n)
    page.wait_for_selector("#finished", state="visible")
    state = page.evaluate("state")
    rows = stored(srv.db)
    assert [[a, s] for _, _, a, s in rows] == state["done"]
    assert len(rows) == n or len(rows) == n - 1  # the last turn may be the hider's
    assert all(a in ("hider", "seeker") for _, _, a, _ in rows)


def test_a_study_in_the_page_consent_play_questionnaire(servers, page, furniture):
    from cdp_symbolic.serve.client import goal_follower

    srv = servers["study"]
    page.goto(srv.base + "/")
    page.evaluate("sessionStorage.clear()")
    page.goto(srv.base + "/")
    page.wait_for_selector("#consent", state="visible")
    assert "build a stool" in page.inner_text("#consent-text")
    assert not page.is_visible("#method") and not page.is_visible("#goal")
    page.fill("#participant", "dana")
    page.click("#start-btn")
    page.wait_for_selector("#game", state="visible")
    assert page.inner_text("#goal-name") == "Stool"
    choose = goal_follower(furniture.bank, "Stool")
    for _ in range(100):
        state = page.evaluate("state")
        if state["finished"]:
            break
        assert "internals" not in state
        n = len(state["done"])
        page.click(f".step-btn[data-step='{choose(state)}']")
        wait_done(page, n + 1)
        page.wait_for_function("n => state.done.length > n", arg=n)
        why = page.inner_text("#robot-why")
        assert "likely" not in why and "cost" not in why  # no belief, no search
    page.wait_for_selector("#q-form", state="visible")
    assert not page.is_visible("#internals")
    page.check("input[name='understood'][value='4']")
    page.check("input[name='helpful'][value='5']")
    page.click("#q-submit")
    page.wait_for_selector("#q-thanks", state="visible")
    raw = sqlite3.connect(f"file:{srv.db}?mode=ro", uri=True)
    rows = raw.execute("SELECT item, value FROM answers ORDER BY item").fetchall()
    method = raw.execute("SELECT method FROM sessions").fetchone()[0]
    raw.close()
    assert rows == [("helpful", 5), ("understood", 4)] and method == "cdp"
    # the next episode: the other method, for the same participant
    page.click("#next-btn")
    page.wait_for_selector("#start-form", state="visible")
    assert page.input_value("#participant") == "dana"
