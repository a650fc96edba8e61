"""The compiler end to end: the kitchen's 30 recipes, artifacts, bad specs (issue 3)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cdp_symbolic.compiler.compile import Options, compile_domain
from cdp_symbolic.policies.checks import check_no_dead_ends

PAPER_RECIPES = {
    "Plain Oatmeal",
    "Fruit Oatmeal",
    "Chocolate Oatmeal",
    "Fruit Chocolate Oatmeal",
    "Plain Parfait",
    "Fruit Parfait",
    "Fruit Nut Parfait",
    "Fruit Chocolate Parfait",
    "Nut Chocolate Parfait",
    "Fruit Nut Chocolate Parfait",
    "Tomato Cheese Pasta",
    "Veggie Pasta",
    "Veggie Cheese Pasta",
    "Veggie Salad",
    "Pasta Salad",
    "Avocado Salad",
    "Nut Avocado Salad",
    "Fruit Avocado Salad",
    "Fruit Nut Salad",
    "Pasta Fruit Nut Salad",
    "Berry Smoothie",
    "Fruit Smoothie",
    "Chocolate Smoothie",
    "Chocolate Fruit Smoothie",
    "Kale Tomato Smoothie",
    "Kale Berry Smoothie",
    "Veggie Stew",
    "Avocado Stew",
    "Cheese Stew",
    "Avocado Cheese Stew",
}
BAD = Path(__file__).parent / "data" / "bad" / "htn"


def test_kitchen_has_the_papers_30_recipes(kitchen) -> None:
    assert set(kitchen.bank.names) == PAPER_RECIPES
    lengths = [g.mean_length for g in kitchen.bank.goals]
    assert 15 < sum(lengths) / len(lengths) < 23  # the paper's 18.7; we report ours


def test_compile_furniture_writes_a_manifest(tmp_path, root) -> None:
    out = tmp_path / "furniture"
    rep = compile_domain(root / "domains" / "furniture", out, opts=Options(fd=True))
    assert rep.written
    m = json.loads((out / "manifest.json").read_text())
    for key in ("domain", "goals", "checks", "timings", "input_hash", "cdp"):
        assert key in m
    assert m["checks"]["fast_downward"] == "passed"
    assert all(g["num_policies"].isdigit() for g in m["goals"])
    assert m["cdp"]["states"] > 0 and "top" in m["cdp"]
    again = compile_domain(root / "domains" / "furniture", out, opts=Options(fd=True))
    assert not again.written  # unchanged inputs: the artifacts are kept as they are
    assert json.loads((out / "manifest.json").read_text()) == m


@pytest.mark.parametrize("spec", sorted(p.name for p in BAD.glob("*.yaml")))
def test_bad_specs_exit_2_with_file_and_line(spec, tmp_path, root, capsys) -> None:
    from cdp_symbolic.cli import _run

    out = tmp_path / "out"
    code = _run(
        [
            str(root / "domains" / "kitchen"),
            "--specs",
            str(BAD / spec),
            "--out",
            str(out),
            "--no-fd",
        ],
        "compile",
    )
    err = capsys.readouterr().err
    assert code == 2, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith(f"{BAD / spec}:") and lines[0].split(":")[1].isdigit()
    assert not out.exists()


def test_bad_spec_from_the_shell_has_no_traceback(tmp_path, root) -> None:
    # the console script beside this interpreter (PATH may hold stale pyenv shims)
    script = Path(sys.executable).parent / "cdp-compile"
    assert script.is_file(), "pip install -e . installs the cdp-compile console script"
    proc = subprocess.run(
        [
            str(script),
            str(root / "domains" / "kitchen"),
            "--specs",
            str(BAD / "unknown_object.yaml"),
            "--out",
            str(tmp_path / "o"),
            "--no-fd",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert "did you mean (gather strawberries)?" in proc.stderr


def test_wrong_robot_steps_never_dead_end_fast_downward(kitchen) -> None:
    """Sampled joint states with wrong robot steps: FD still reaches each goal."""
    from cdp_symbolic.compiler.reachability import fd_reachable

    rng = np.random.default_rng(5)
    for g in kitchen.bank.goals[::6]:
        assert check_no_dead_ends(kitchen.task, g, rng, 20).ok
    # one sampled state per checked goal, handed to Fast Downward as a new initial state
    from unified_planning.shortcuts import FALSE, TRUE

    task = kitchen.task
    problem = kitchen.model.problem
    for g in kitchen.bank.goals[::10]:
        state = task.init
        apps = [i for i in task.applicable(state) if task.actions[i].agent == "robot"]
        for _ in range(6):
            a = apps[int(rng.integers(len(apps)))]
            state = task.successor(state, a)
            apps = [i for i in task.applicable(state) if task.actions[i].agent == "robot"]
        q = problem.clone()
        true_atoms = task.state_atoms(state)
        for fl in list(q.initial_values):
            name = "(" + " ".join([fl.fluent().name, *(str(a) for a in fl.args)]) + ")"
            q.set_initial_value(fl, TRUE() if name in true_atoms else FALSE())
        res = fd_reachable(q, {g.name: g.goal.condition})
        assert res[g.name][0], g.name
