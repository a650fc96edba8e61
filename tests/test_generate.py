"""`cdp generate`: families of synthetic domains that compile, diagnose and evaluate."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cdp_symbolic.cli import _run
from cdp_symbolic.generate import PARAMS, draw_params, generate, load_family

ROOT = Path(__file__).resolve().parent.parent
SMALL = ROOT / "studies" / "generated-small.yaml"


@pytest.fixture(scope="module")
def family_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("gen") / "family"
    assert _run(["generate", str(SMALL), "--out", str(out)], None) == 0
    return out


def test_the_small_family_covers_every_parameter() -> None:
    ps = draw_params(load_family(SMALL))
    assert 6 <= len(ps) <= 8
    for key in PARAMS:
        assert len({p[key] for p in ps}) > 1, key  # every parameter varies
    # the structures the probe left untested are each present in some domain
    assert any(p["human_only"] for p in ps)
    assert any(p["enabling"] for p in ps)
    assert any(p["blocking"] for p in ps)
    assert any(p["clique"] > 1 and p["prefix"] > 1 for p in ps)  # a real prefix clique
    assert any(p["choices"] for p in ps)
    assert len({p["epsilon"] for p in ps}) > 1  # human noise, recorded for cdp eval


def test_layout_and_params_json(family_dir: Path) -> None:
    index = json.loads((family_dir / "family.json").read_text())
    names = [d["name"] for d in index["domains"]]
    assert sorted(p.name for p in (family_dir / "domains").iterdir()) == sorted(names)
    for entry in index["domains"]:
        d = family_dir / "domains" / entry["name"]
        assert {p.name for p in d.iterdir()} == {"domain.pddl", "problem.pddl", "params.json"}
        assert json.loads((d / "params.json").read_text()) == entry
        assert (family_dir / "htn_specs" / entry["name"] / "goals.yaml").is_file()
    assert (family_dir / ".cdp-output.json").is_file()  # one marked output folder


def _domains(family_dir: Path) -> list[Path]:
    return sorted((family_dir / "domains").iterdir())


@pytest.fixture(scope="module")
def compiled(family_dir: Path) -> dict:
    """Each domain compiled in process to its default ``build/<name>`` (beside
    ``domains/``), so that the later loads read the manifest instead of parsing."""
    from cdp_symbolic.compiler.compile import compile_domain

    return {d.name: compile_domain(d) for d in _domains(family_dir)}


def test_every_domain_compiles_with_every_check_passing(family_dir: Path, compiled) -> None:
    for d in _domains(family_dir):
        params = json.loads((d / "params.json").read_text())
        rep = compiled[d.name]
        assert rep.out == family_dir / "build" / d.name
        checks = rep.manifest["checks"]
        assert checks["static"] == "passed" and checks["executable"] == "passed", d.name
        assert checks["executable_mode"] == "exact"
        assert checks["dead_ends"].startswith("proved"), checks["dead_ends"]
        assert checks["fast_downward"] == "passed" and checks["pddlgym"] == "compatible"
        assert len(rep.manifest["goals"]) == params["goals"]
        if params["blocking"]:  # the seal makes the domain non-monotone: searched, not static
            assert "exhaustive search" in checks["dead_ends"]


def test_structures_do_what_they_say(family_dir: Path, compiled) -> None:
    """Human-only steps have no robot action; unlock enables use; seal closes pass."""
    from cdp_symbolic.compiler.pipeline import load

    for d in _domains(family_dir):
        params = json.loads((d / "params.json").read_text())
        task = load(d).task
        init = task.init
        for g in range(params["goals"]):
            if params["human_only"]:
                step = f"(hdo g{g}h0)"
                assert task.step_action("human", step) is not None
                rob = task.step_action("robot", step)
                assert rob is None or rob not in task.applicable(init)
            if params["enabling"]:
                use = task.step_action("human", f"(use u{g} k{g})")
                unlock = task.step_action("robot", f"(unlock k{g})")
                assert use not in task.applicable(init)
                after = task.successor(init, unlock)
                assert use in task.applicable(after)
            if params["blocking"]:
                nxt = (g + 1) % params["goals"]
                pas = task.step_action("human", f"(pass q{nxt} b{g})")
                assert pas in task.applicable(init)
                s = task.successor(init, task.step_action("human", f"(hdo g{g}b)"))
                seal = task.step_action("robot", f"(seal b{g} g{g}b)")
                assert seal not in task.applicable(init) and seal in task.applicable(s)
                s = task.successor(s, seal)
                assert pas not in task.applicable(s)  # the robot's seal closed the step


def test_diagnose_runs_on_each(family_dir: Path, compiled, capsys) -> None:
    for d in _domains(family_dir):
        capsys.readouterr()
        assert _run(["diagnose", str(d), "--json"], None) == 0
        data = json.loads(capsys.readouterr().out)
        params = json.loads((d / "params.json").read_text())
        assert len(data["goals"]) == params["goals"]
        # the goals share the prefix: no pair is told apart before it is done
        assert data["wcd_max"] >= params["prefix"]


def test_eval_passive_and_oracle_headroom(family_dir: Path, compiled, tmp_path) -> None:
    d = next(
        d for d in _domains(family_dir) if json.loads((d / "params.json").read_text())["enabling"]
    )
    out = tmp_path / "ev"
    code = _run(
        ["eval", str(d), "--methods", "passive,oracle", "--trials", "1", "--seed", "0",
         "--out", str(out)],
        None,
    )  # fmt: skip
    assert code == 0
    res = json.loads((out / "results.json").read_text())["methods"]
    assert res["oracle"]["extra_steps"]["mean"] == 0.0  # it knows the goal
    assert res["passive"]["extra_steps"]["mean"] - res["oracle"]["extra_steps"]["mean"] >= 0.0


def test_same_seed_same_bytes(tmp_path) -> None:
    outs = []
    for k in range(2):
        out = tmp_path / f"run{k}"
        assert _run(["generate", str(SMALL), "--out", str(out)], None) == 0
        outs.append({p.relative_to(out).as_posix(): p.read_bytes() for p in out.rglob("*")
                     if p.is_file() and p.name != ".cdp-output.json"})  # fmt: skip
    assert outs[0] == outs[1]
    text = SMALL.read_text().replace("seed: 1", "seed: 2")
    other = tmp_path / "other.yaml"
    other.write_text(text)
    assert [g.params for g in generate(load_family(other))] != [
        g.params for g in generate(load_family(SMALL))
    ]


def test_enumerate_walks_the_grid_in_order(tmp_path) -> None:
    f = tmp_path / "f.yaml"
    f.write_text("name: e\nseed: 0\ncount: 4\nmode: enumerate\nparams:\n  goals: [2, 3]\n"
                 "  specific: {min: 1, max: 2}\n")  # fmt: skip
    ps = draw_params(load_family(f))
    assert [(p["goals"], p["specific"]) for p in ps] == [(2, 1), (2, 2), (3, 1), (3, 2)]
    f.write_text(f.read_text().replace("count: 4", "count: 5"))
    with pytest.raises(Exception, match="fewer than count 5"):
        draw_params(load_family(f))
    f.write_text(f.read_text().replace("count: 5", "count: 8") + "  epsilon: [0, 0.05]\n")
    ps = draw_params(load_family(f))  # epsilon is the last axis of the grid
    assert [(p["goals"], p["specific"], p["epsilon"]) for p in ps[:3]] == [
        (2, 1, 0.0),
        (2, 1, 0.05),
        (2, 2, 0.0),
    ]


H = "name: x\nseed: 0\ncount: 1\n"  # a good head: line 4 on is the test's own
BAD = [
    ("", "1:1", "empty family file"),
    (H, "1:1", "needs a top-level 'params'"),
    (H + "params:\n  goals: [2, 9]\n", "5:14", "goals: expected an integer in [2, 6], found 9"),
    (H + "params:\n  golas: [2]\n", "5:3", "unknown key 'golas'"),
    ("name: x\nseed: -1\ncount: 2\nparams: {}\n", "2:7", "seed: expected an integer"),
    ("name: x\nseed: 0\ncount: 0\nparams: {}\n", "3:8", "count: expected an integer in [1,"),
    ("name: X Y\nseed: 0\ncount: 1\nparams: {}\n", "1:7", "expected a name"),
    (H + "params:\n  prefix: {min: 3, max: 1}\n", "5:25", "expected max >= min"),
    (H + "params:\n  prefix: [1, 1]\n", "5:15", "listed twice"),
    (H + "mode: sample\nparams: {}\n", "4:7", "expected mode draw or enumerate"),
    (H + "params: [1\n", "", "YAML syntax error"),
    (H + "params:\n  goals: '3'\n", "5:10", "found the string '3'"),
    (H + "params:\n  epsilon: [0, 1.5]\n", "5:16", "epsilon: expected a number in [0, 1]"),
    (H + "params:\n  epsilon: [.nan]\n", "5:13", "epsilon: expected a number in [0, 1]"),
    (H + "params:\n  epsilon: [0.1, 0.1]\n", "5:18", "listed twice"),
    (H + "params:\n  epsilon: [low]\n", "5:13", "found the string 'low'"),
    (H + "params:\n  blocking: [1]\n  goals: [6]\n  specific: [6]\n", "", "at most 13 distinct"),
]  # fmt: skip


@pytest.mark.parametrize(("text", "where", "message"), BAD)
def test_bad_family_files_one_located_line_exit_2(text, where, message, tmp_path, capsys) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    out = tmp_path / "out"
    assert _run(["generate", str(f), "--out", str(out)], None) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert message in err and "Traceback" not in err
    if where:
        assert f"{f}:{where}:" in err, err
    assert not out.exists()  # nothing written


def test_missing_and_special_family_paths(tmp_path, capsys) -> None:
    for path in (tmp_path / "nope.yaml", tmp_path, Path("/dev/zero")):
        assert _run(["generate", str(path), "--out", str(tmp_path / "o")], None) == 2
        assert len(capsys.readouterr().err.strip().splitlines()) == 1
