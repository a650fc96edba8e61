"""The command line: the registry, determinism, JSON shapes, and input errors."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys

import pytest

from cdp_symbolic.cli import COMMANDS, _run


def test_every_registered_command_exists() -> None:
    for name, mod in COMMANDS.items():
        assert importlib.util.find_spec(f"cdp_symbolic.commands.{mod}") is not None, name


def test_import_loads_neither_torch_nor_pddlgym() -> None:
    code = (
        "import sys, cdp_symbolic, cdp_symbolic.cli, cdp_symbolic.compiler.pipeline, "
        "cdp_symbolic.baselines, cdp_symbolic.learning; "
        "print('torch' in sys.modules, 'pddlgym' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["False", "False"]


def _out(capsys, argv):
    code = _run(argv, None)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_sample_same_seed_same_bytes(capsys, root) -> None:
    argv = [
        "sample",
        str(root / "domains" / "kitchen"),
        "--goal",
        "Plain Parfait",
        "-n",
        "4",
        "--seed",
        "9",
        "--json",
    ]
    code, a, _ = _out(capsys, argv)
    _, b, _ = _out(capsys, argv)
    assert code == 0 and a == b
    data = json.loads(a)
    assert data["goal"] == "Plain Parfait" and len(data["sequences"]) == 4
    assert all(s.startswith("(") for seq in data["sequences"] for s in seq)


def test_belief_json_and_decisive_steps(capsys, root) -> None:
    code, out, _ = _out(
        capsys,
        [
            "belief",
            str(root / "domains" / "kitchen"),
            "--history",
            "human:(gather oats), robot:(gather yogurt)",
            "--json",
        ],
    )
    assert code == 0
    data = json.loads(out)
    assert set(data) >= {"belief", "next_steps", "M", "is_cdp"}
    alive = set(data["belief"])
    assert any("Oatmeal" in g for g in alive) and any("Parfait" in g for g in alive)
    assert not any("Smoothie" in g for g in alive)  # no smoothie uses oats
    assert sum(data["belief"].values()) == pytest.approx(1.0)
    steps = {d["step"] for d in data["decisive_steps"]}
    assert steps & {"(gather salt)", "(gather sugar)"}


@pytest.mark.parametrize(
    ("history", "needle"),
    [
        ("human:(gather oats), robot:(pour oats glass)", "history step 2"),
        ("human:(gather oats), human:(gather oats)", "already done"),
        ("human:(fly away)", "history step 1"),
        ("human gather oats", "1:7: error: expected ':' after the agent name 'human'"),
    ],
)
def test_bad_history_names_the_first_bad_step(capsys, root, history, needle) -> None:
    code, _, err = _out(capsys, ["belief", str(root / "domains" / "kitchen"), "--history", history])
    assert code == 2 and needle in err and "Traceback" not in err


def test_unknown_method_and_goal_are_input_errors(capsys, root, tmp_path) -> None:
    code, _, err = _out(
        capsys,
        [
            "eval",
            str(root / "domains" / "furniture"),
            "--methods",
            "cdpp",
            "--out",
            str(tmp_path / "e"),
        ],
    )
    assert code == 2 and "did you mean cdp" in err
    code, _, err = _out(capsys, ["play", str(root / "domains" / "furniture"), "--goal", "Chiar"])
    assert code == 2 and "Chair" in err


def test_eval_writes_its_files_and_is_deterministic(capsys, root, tmp_path) -> None:
    argv = [
        "eval",
        str(root / "domains" / "furniture"),
        "--methods",
        "cdp,passive,oracle",
        "--trials",
        "1",
        "--seed",
        "2",
        "--out",
    ]
    assert _out(capsys, [*argv, str(tmp_path / "a")])[0] == 0
    assert _out(capsys, [*argv, str(tmp_path / "b")])[0] == 0
    for f in ("results.json", "results.md", "episodes.jsonl", "results.png"):
        assert (tmp_path / "a" / f).is_file()
    a = (tmp_path / "a" / "results.json").read_bytes()
    assert a == (tmp_path / "b" / "results.json").read_bytes()
    res = json.loads(a)
    assert set(res["methods"]["cdp"]) >= {
        "first_correct",
        "last_incorrect",
        "extra_steps",
        "pct_correct",
        "first_correct_top3",
        "last_incorrect_top3",
        "pct_correct_top3",
    }
    assert res["methods"]["oracle"]["extra_steps"]["mean"] == 0.0


def test_play_prints_the_episode(capsys, root) -> None:
    code, out, _ = _out(
        capsys, ["play", str(root / "domains" / "furniture"), "--goal", "Stool", "--method", "cdp"]
    )
    assert code == 0 and "Stool" in out and "human" in out and "robot" in out


def test_compile_a_hide_and_seek_map(capsys, root, tmp_path) -> None:
    code, out, err = _out(
        capsys,
        [
            "compile",
            str(root / "domains" / "hide_and_seek" / "small-dense-room"),
            "--out",
            str(tmp_path),
        ],
    )
    assert code == 0, err
    assert "CDP map" in out
    for f in ("manifest.json", "cdp_map.json", "cdp_heatmap.png"):
        assert (tmp_path / f).is_file()


def test_ground_summary_json(capsys, root) -> None:
    code, out, _ = _out(capsys, ["ground", str(root / "domains" / "kitchen"), "--json"])
    assert code == 0
    data = json.loads(out)
    assert data["agents"] == ["human", "robot"]
    by = {(r["schema"], r["agent"]): r["actions"] for r in data["by_schema"]}
    assert by[("pour", "human")] == by[("pour", "robot")] > 0
    assert sum(by.values()) == data["ground_actions"]


def test_version_and_every_option_states_its_default(capsys) -> None:
    from cdp_symbolic import __version__
    from cdp_symbolic.cli import build_parser

    with pytest.raises(SystemExit) as exc:
        _run(["--version"], None)
    assert exc.value.code == 0 and __version__ in capsys.readouterr().out
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, sp in sub.choices.items():
        for a in sp._actions:
            if a.option_strings and a.dest != "help":
                assert a.help and ("default" in a.help or "required" in a.help), (name, a.dest)
