"""``cdp play`` drives the session (issue 21) and its issue-20 fixes: a did-you-mean or
the list of methods for an unknown ``--method``, ``--gif`` refused on a collaborative
domain, and the header's length of a goal whose choices differ in length."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from cdp_symbolic.cli import _run
from cdp_symbolic.evaluation.options import EvalOptions
from cdp_symbolic.evaluation.runner import Job, run_here


def _cli(argv: list[str], capsys) -> tuple[int, str, str]:
    try:
        rc = _run(argv, None)
    except SystemExit as exc:  # argparse
        rc = int(exc.code or 0)
    got = capsys.readouterr()
    return rc, got.out, got.err


def test_play_is_the_eval_episode(root: Path, kitchen, capsys) -> None:
    argv = ["play", str(root / "domains/kitchen"), "--goal", "Fruit Parfait", "--json"]
    argv += ["--method", "igm-best-leaf", "--seed", "4", "--trial", "2", "--epsilon", "0.1"]
    rc, out, _ = _cli(argv, capsys)
    assert rc == 0
    goal = kitchen.bank.index("Fruit Parfait")
    (ep,) = run_here(
        kitchen.task, kitchen.bank, [Job("igm-best-leaf", goal, 2)], 4, EvalOptions(epsilon=0.1)
    )
    assert json.loads(out) == json.loads(json.dumps(ep.to_json()))


@pytest.mark.parametrize(
    ("method", "want"),
    [("nope", "choose one of cdp, cdp-general"), ("cpd", "did you mean cdp?")],
)
def test_an_unknown_method_names_the_choices(root: Path, method, want, capsys) -> None:
    rc, out, err = _cli(["play", str(root / "domains/kitchen"), "--method", method], capsys)
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("--method: error: ") and want in err


def test_an_unknown_seeker_for_play_names_the_option(root: Path, capsys) -> None:
    folder = str(root / "domains/hide_and_seek/crossroad")
    rc, _, err = _cli(["play", folder, "--method", "nope"], capsys)
    assert rc == 2 and err.startswith("--method: error: ") and "random-explore" in err
    rc, _, err = _cli(["play", folder, "--method", "cdp,min-distance"], capsys)
    assert rc == 2 and err.count("\n") == 1 and "expected one method" in err


def test_gif_is_refused_on_a_collaborative_domain(root: Path, tmp_path: Path, capsys) -> None:
    gif = tmp_path / "x.gif"
    rc, out, err = _cli(["play", str(root / "domains/kitchen"), "--gif", str(gif)], capsys)
    assert rc == 2 and out == "" and err.count("\n") == 1
    assert err.startswith("--gif: error: ") and "hide-and-seek" in err
    assert not gif.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("longer", ["screwdriver", "allen_key"])
def test_the_header_gives_the_resolved_length_and_the_branch_range(
    root: Path, tmp_path: Path, capsys, longer: str
) -> None:
    # one of the Table's tool branches gains a step: its branches take 8 or 9 steps; the
    # robot fetches (fetch allen_key) first (name order), so that branch is resolved
    shutil.copytree(root / "domains/furniture", tmp_path / "domains/furniture")
    shutil.copytree(root / "htn_specs/furniture", tmp_path / "htn_specs/furniture")
    spec = tmp_path / "htn_specs/furniture/table.yaml"
    text = spec.read_text()
    old = f'- chain: ["(fetch {longer})", "(tighten tabletop {longer})"]'
    assert old in text
    spec.write_text(
        text.replace(
            old, f'- chain: ["(fetch {longer})", "(tighten tabletop {longer})", "(fetch seat)"]'
        )
    )
    folder = str(tmp_path / "domains/furniture")
    argv = ["play", folder, "--goal", "Table", "--method", "passive"]
    rc, js, _ = _cli([*argv, "--json"], capsys)
    assert rc == 0
    ep = json.loads(js)
    done = {t["step"] for t in ep["turns"]}
    want = 9 if f"(tighten tabletop {longer})" in done else 8
    assert ep["goal_steps"] == want == (9 if longer == "allen_key" else 8)
    rc, out, _ = _cli(argv, capsys)
    assert rc == 0
    header = next(line for line in out.splitlines() if line.startswith("Table ("))
    assert header.startswith(f"Table ({want} steps as resolved; its branches take 8-9) with")


def test_a_goal_of_one_length_keeps_the_plain_header(root: Path, capsys) -> None:
    # an unchanged goal keeps the plain header
    rc, out, _ = _cli(["play", str(root / "domains/furniture"), "--goal", "Table"], capsys)
    assert rc == 0 and any(line.startswith("Table (8 steps) with") for line in out.splitlines())
