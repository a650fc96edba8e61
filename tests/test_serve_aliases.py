"""The kitchen's and the furniture's ``aliases.yaml``: what people say is mapped to
the step they mean, against every step of the domain at once (the hardest legal set:
a step that leads there leads in any legal set holding it), and an unclear sentence
gets candidates, not a guess. The aliases do not shape the compile: its input hash is
the same with and without the file."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from cdp_symbolic.serve.text import MAX_PHRASES, load_aliases, match, phrases

ROOT = Path(__file__).resolve().parent.parent

KITCHEN = [
    ("I'll get the oats", "(gather oats)"),  # the page's own example
    ("grab the yogurt", "(gather yogurt)"),
    ("I'll gather the yogurt", "(gather yogurt)"),
    ("let me get the chocolate", "(gather chocolate_chips)"),
    ("grab a banana", "(gather bananas)"),
    ("get the measuring cup", "(gather measuring_cup)"),
    ("get the big spoon", "(gather serving_spoon)"),
    ("take the glass", "(gather glass)"),
    ("put the oats in the pan", "(pour oats pan)"),
    ("add the strawberries to the bowl", "(pour strawberries bowl)"),
    ("pour the water into the pot", "(pour water pan)"),
    ("stir the bowl", "(mix bowl)"),
    ("I'll cook the oats", "(cook oats)"),
    ("switch on the stove", "(turn_on stove)"),
    ("turn the blender on", "(turn_on blender)"),
    ("fill the cup with water", "(collect_water measuring_cup)"),
    ("turn the heat down", "(reduce_heat stove)"),
    ("blend it", "(blend blender)"),
    ("serve the smoothie", "(serve blender)"),
    ("dish up the oatmeal", "(serve pan)"),
]
FURNITURE = [
    ("I'll grab the seat", "(fetch seat)"),
    ("get the table top", "(fetch tabletop)"),
    ("fetch the front legs", "(fetch front_legs)"),
    ("bring me the screwdriver", "(fetch screwdriver)"),
    ("get the allen key", "(fetch allen_key)"),
    ("attach the front legs to the seat", "(attach front_legs seat)"),
    ("put the back legs on the seat", "(attach back_legs seat)"),
    ("fit the backrest to the seat", "(attach backrest seat)"),
    ("attach the footrest to the table top", "(attach footrest tabletop)"),
    ("I'll attach the front legs seat", "(attach front_legs seat)"),
    ("tighten the seat with the screwdriver", "(tighten seat screwdriver)"),
    ("fasten the tabletop with the allen key", "(tighten tabletop allen_key)"),
    ("flip the seat", "(flip seat)"),
    ("stand the table up", "(flip tabletop)"),
    ("turn the chair over", "(flip seat)"),
]
UNCLEAR = {
    "kitchen": ["hmm, that thing", "oats", "the pan", "get the spoon"],
    "furniture": ["hmm, that thing", "the legs", "attach the legs", "tighten it"],
}


@pytest.mark.parametrize("which,table", [("kitchen", KITCHEN), ("furniture", FURNITURE)])
def test_spoken_sentences_map_to_the_step_meant(which, table, request) -> None:
    dom = request.getfixturevalue(which)
    al = load_aliases(ROOT / "domains" / which)
    steps = list(dom.bank.vocab.steps)
    # every key names a schema, an object or a step of the domain; no step's
    # spellings hit the cap (a dropped spelling would be a silent gap)
    words = {w for s in steps for w in s.strip("()").split()}
    assert set(al.actions) | set(al.objects) <= words
    assert set(al.steps) <= set(steps)
    assert all(len(phrases(s, al)) < MAX_PHRASES for s in steps)
    for text, want in table:
        m = match(text, steps, al)
        assert m.step == want, (text, m.candidates)
    for text in UNCLEAR[which]:
        m = match(text, steps, al)
        assert m.step is None, (text, m.candidates)
        assert len(m.candidates) == 3
    if which == "kitchen":  # without the file the page's own example asks instead
        assert match("I'll get the oats", steps).step is None


def test_the_aliases_file_is_not_a_compile_input(tmp_path) -> None:
    from cdp_symbolic.compiler.compile import Options, _input_hash

    for which in ("kitchen", "furniture"):
        dom = tmp_path / "domains" / which
        shutil.copytree(ROOT / "domains" / which, dom)
        shutil.copytree(ROOT / "htn_specs" / which, tmp_path / "htn_specs" / which)
        with_file = _input_hash(dom, None, Options())
        (dom / "aliases.yaml").unlink()
        assert _input_hash(dom, None, Options()) == with_file


def test_the_pages_own_example_is_taken_by_the_server(kitchen, tmp_path) -> None:
    """``cdp serve domains/kitchen`` reads the file: "I'll get the oats" is a step."""
    pytest.importorskip("fastapi")
    pytest.importorskip("httpx")
    from fastapi.testclient import TestClient

    from cdp_symbolic.evaluation.options import EvalOptions
    from cdp_symbolic.serve.app import build_app
    from cdp_symbolic.serve.game import collab_domain
    from cdp_symbolic.serve.service import Service
    from cdp_symbolic.serve.store import open_store

    dom = collab_domain(kitchen, ROOT / "domains" / "kitchen")
    store = open_store(tmp_path / "db" / "sessions.db", {"domain": "kitchen", "epsilon": "0.0"})
    c = TestClient(build_app(Service(dom, store, method="passive", options=EvalOptions())))
    r = c.post("/api/sessions", json={"goal": "Plain Oatmeal", "participant": "p0"}).json()
    resp = c.post(
        f"/api/sessions/{r['id']}/human",
        json={"text": "I'll get the oats"},
        headers={"Authorization": f"Bearer {r['token']}"},
    ).json()
    assert resp["parsed"] == "(gather oats)"
    assert resp["state"]["done"][0] == ["human", "(gather oats)"]
    store.close()
