"""The output rule (artifacts.py) and the argument table (commands/args.py).

Every command that writes refuses what it did not write, leaves nothing half-written,
honours the umask and cleans up after a killed run; every bad argument value gives
exit 2, one line on stderr, no traceback and no output folder.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cdp_symbolic.artifacts import (
    MARKER,
    OutputPolicy,
    OutputRefused,
    check_output,
    read_marker,
    staged_dir,
    write_dir_atomic,
)
from cdp_symbolic.cli import _run, build_parser
from cdp_symbolic.commands.args import MAX_SAMPLES, RULES

ROOT = Path(__file__).resolve().parent.parent
FURNITURE = str(ROOT / "domains" / "furniture")


def _eval(out, *extra):
    return [
        "eval",
        FURNITURE,
        "--methods",
        "passive",
        "--trials",
        "1",
        "--goals",
        "Chair",
        "--out",
        str(out),
        *extra,
    ]


def _cli(capsys, argv):
    code = _run(argv, None)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _one_error_line(err: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "error" in lines[0] and "Traceback" not in err, err


# --- the --out rule ---------------------------------------------------------------------


def test_new_folder_is_marked_and_rerun_replaces_it(capsys, tmp_path):
    out = tmp_path / "res"
    assert _cli(capsys, _eval(out))[0] == 0
    marker = read_marker(out)
    assert marker["command"] == "eval" and "results.json" in marker["files"]
    first = (out / "results.json").read_bytes()
    assert _cli(capsys, _eval(out))[0] == 0
    assert (out / "results.json").read_bytes() == first
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_an_existing_file_is_refused_and_kept(capsys, tmp_path):
    f = tmp_path / "notes.txt"
    f.write_text("mine")
    code, _, err = _cli(capsys, _eval(f))
    assert code == 2 and f.read_text() == "mine"
    _one_error_line(err)
    assert "not a folder" in err


def test_a_user_folder_and_its_files_survive(capsys, tmp_path):
    d = tmp_path / "results"
    d.mkdir()
    (d / "thesis.tex").write_text("years of work")
    for extra in ((), ("--force",)):  # --force never touches an unmarked folder
        code, _, err = _cli(capsys, _eval(d, *extra))
        assert code == 2 and (d / "thesis.tex").read_text() == "years of work"
        _one_error_line(err)
    assert sorted(p.name for p in d.iterdir()) == ["thesis.tex"]


def test_a_marked_folder_with_a_user_file_needs_force(capsys, tmp_path):
    out = tmp_path / "res"
    assert _cli(capsys, _eval(out))[0] == 0
    (out / "my_notes.md").write_text("keep me")
    code, _, err = _cli(capsys, _eval(out))
    assert code == 2 and (out / "my_notes.md").read_text() == "keep me"
    assert "my_notes.md" in err and "--force" in err
    assert _cli(capsys, _eval(out, "--force"))[0] == 0
    assert not (out / "my_notes.md").exists() and read_marker(out) is not None


def test_an_empty_folder_is_accepted(capsys, tmp_path):
    out = tmp_path / "empty"
    out.mkdir()
    assert _cli(capsys, _eval(out))[0] == 0 and read_marker(out) is not None


@pytest.mark.parametrize("bad", [".", "..", "", "/", "/proc/cdp", "/sys/x"])
def test_special_paths_are_refused(capsys, tmp_path, monkeypatch, bad):
    monkeypatch.chdir(tmp_path)
    code, _, err = _cli(capsys, _eval(bad))
    assert code == 2
    _one_error_line(err)
    assert sorted(os.listdir(tmp_path)) == []


@pytest.mark.parametrize(
    "target", ["domains/furniture", "domains/furniture/sub", "htn_specs/furniture", "domains"]
)
def test_inputs_are_never_written(capsys, target):
    before = sorted(str(p) for p in (ROOT / "domains").rglob("*"))
    code, _, err = _cli(capsys, _eval(ROOT / target))
    assert code == 2 and "input" in err
    assert sorted(str(p) for p in (ROOT / "domains").rglob("*")) == before


def test_compile_into_its_own_domain_is_refused(capsys):
    code, _, err = _cli(capsys, ["compile", FURNITURE, "--out", FURNITURE, "--no-fd"])
    assert code == 2 and (ROOT / "domains/furniture/domain.pddl").exists()
    _one_error_line(err)


@pytest.mark.parametrize(
    "argv",
    [
        ["dataset", FURNITURE, "--per-goal", "2", "--out", "{file}"],
        ["compile", FURNITURE, "--no-fd", "--out", "{file}"],
        ["dataset", FURNITURE, "--per-goal", "2", "--out", "{dir}"],
        ["play", str(ROOT / "domains/hide_and_seek/small-dense-room"), "--gif", "{dir}"],
        ["play", str(ROOT / "domains/hide_and_seek/small-dense-room"), "--gif", "{file}"],
    ],
)
def test_every_writer_obeys_the_rule(capsys, tmp_path, argv):
    f, d = tmp_path / "f.bin", tmp_path / "d"
    f.write_bytes(b"user")
    d.mkdir()
    (d / "u.txt").write_text("user")
    argv = [a.format(file=f, dir=d) for a in argv]
    code, _, err = _cli(capsys, argv)
    assert code == 2, err
    _one_error_line(err)
    assert f.read_bytes() == b"user" and (d / "u.txt").read_text() == "user"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d", "f.bin"]


def test_check_output_library_rules(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputRefused, match="not a folder"):
        check_output(tmp_path / "f")
    with pytest.raises(OutputRefused, match="input"):
        check_output(tmp_path / "in" / "out", OutputPolicy(protected=(tmp_path / "in",)))
    with pytest.raises(OutputRefused, match="folder"):
        check_output(tmp_path, kind="file")
    check_output(tmp_path / "new")  # fine, and nothing created
    assert not (tmp_path / "new").exists()


# --- atomicity, stale temporaries, permissions ------------------------------------------


def test_an_interrupted_write_leaves_the_old_folder(tmp_path):
    out = tmp_path / "o"
    write_dir_atomic(out, {"a.txt": "old"})
    with pytest.raises(KeyboardInterrupt), staged_dir(out) as tmp:
        (tmp / "a.txt").write_text("new")
        raise KeyboardInterrupt
    assert (out / "a.txt").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def test_an_interrupted_dataset_leaves_nothing(tmp_path, monkeypatch):
    from cdp_symbolic.compiler.pipeline import load
    from cdp_symbolic.learning import dataset

    dom = load(FURNITURE)
    calls = []

    def boom(*args):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args)

    real = dataset.build_goal_part
    monkeypatch.setattr(dataset, "build_goal_part", boom)
    with pytest.raises(KeyboardInterrupt):
        dataset.build_dataset(
            dom.bank, tmp_path / "ds", per_goal=3, seed=0, domain="f", domain_hash="h"
        )
    assert list(tmp_path.iterdir()) == []


def test_a_killed_run_is_cleaned_up_by_the_next(tmp_path):
    out = tmp_path / "ds"
    cmd = [
        sys.executable,
        "-m",
        "cdp_symbolic.cli",
        "dataset",
        str(ROOT / "domains/kitchen"),
        "--per-goal",
        "200000",
        "--seed",
        "0",
        "--out",
        str(out),
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not any(
        p.name.startswith(".ds.tmp-") and any(p.rglob("part-*")) for p in tmp_path.iterdir()
    ):
        time.sleep(0.1)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    stale = [p for p in tmp_path.iterdir() if p.name.startswith(".ds.tmp-")]
    assert stale and not out.exists()
    assert _run(["dataset", FURNITURE, "--per-goal", "2", "--out", str(out)], None) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]


def test_a_live_runs_temporary_is_left_alone(tmp_path):
    live = tmp_path / f".o.tmp-{os.getppid()}-abc"
    live.mkdir()
    write_dir_atomic(tmp_path / "o", {"a": "1"})
    assert live.exists()


@pytest.mark.parametrize(
    "mask,dmode,fmode", [(0o022, 0o755, 0o644), (0o027, 0o750, 0o640), (0o077, 0o700, 0o600)]
)
def test_modes_follow_the_umask(tmp_path, mask, dmode, fmode):
    old = os.umask(mask)
    try:
        write_dir_atomic(tmp_path / "o", {"a.txt": "x", "sub/b.txt": "y"})
    finally:
        os.umask(old)
    o = tmp_path / "o"
    assert o.stat().st_mode & 0o777 == dmode and (o / "sub").stat().st_mode & 0o777 == dmode
    for f in ("a.txt", "sub/b.txt", MARKER):
        assert (o / f).stat().st_mode & 0o777 == fmode, f


# --- the dataset split ------------------------------------------------------------------


def test_no_sequence_is_in_both_splits(tmp_path):
    from cdp_symbolic.compiler.pipeline import load
    from cdp_symbolic.learning.dataset import build_dataset

    dom = load(ROOT / "domains/kitchen")
    card = build_dataset(
        dom.bank, tmp_path / "ds", per_goal=400, seed=1, domain="kitchen", domain_hash="h"
    )
    seqs = {}
    for split in ("train", "val"):
        with open(tmp_path / "ds" / f"{split}.jsonl") as fh:
            seqs[split] = {tuple(json.loads(line)["steps"]) for line in fh}
    assert seqs["train"] and seqs["val"] and not seqs["train"] & seqs["val"]
    assert card["counts"]["duplicates"] > 0  # small recipes repeat at 400 draws
    parfait = card["counts"]["per_goal"]["Plain Parfait"]
    assert parfait["distinct"] + parfait["duplicates"] == 400 and parfait["distinct"] <= 720


# --- every argument of every subcommand --------------------------------------------------


def _bad_values(rule) -> list[str]:
    bad = []
    if rule.kind is float:
        bad += ["nan", "inf", "-inf"]
    if rule.lo is not None:
        lo = rule.lo if rule.lo_open else rule.lo - 1
        bad.append(str(int(lo)) if rule.kind is int else str(lo))
    if rule.hi is not None and rule.hi < 2**62:
        hi = rule.hi if rule.hi_open else rule.hi + 1
        bad.append(str(int(hi)) if rule.kind is int else str(hi))
    return bad


def _cases():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, sp in sub.choices.items():
        for action in sp._actions:
            if action.dest in RULES and action.option_strings:
                for v in _bad_values(RULES[action.dest]):
                    yield pytest.param(name, sp, action, v, id=f"{name}-{action.dest}={v}")


def _base_argv(name, sp, out):
    argv = [name]
    for a in sp._actions:
        if not a.option_strings and a.dest not in ("help", "command"):
            argv.append(FURNITURE)
        elif a.required:
            value = (
                a.choices and sorted(a.choices)[0] or ("Chair" if a.dest == "goal" else str(out))
            )
            argv += [a.option_strings[0], value]
    return argv


@pytest.mark.parametrize("name,sp,action,value", list(_cases()))
def test_every_bad_argument_exits_2_before_any_work(capsys, tmp_path, name, sp, action, value):
    out = tmp_path / "out"
    argv = _base_argv(name, sp, out)
    if action.dest not in ("out",):
        argv += [f"{action.option_strings[0]}={value}"]
    code, stdout, err = _cli(capsys, argv)
    assert code == 2, (argv, err)
    _one_error_line(err)
    assert action.option_strings[0] in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def _all_parsers(parser, prefix=""):
    """Every (command path, parser) below ``parser``, nested sub-commands included."""
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, sp in a.choices.items():
                yield f"{prefix}{name}", sp
                yield from _all_parsers(sp, f"{prefix}{name} ")


def test_the_table_covers_every_numeric_option():
    parsers = list(_all_parsers(build_parser()))
    assert any(" " in name for name, _ in parsers)  # nested ones (export hddl|gr) reached
    unchecked = [
        f"{n} {a.option_strings[0]}"
        for n, sp in parsers
        for a in sp._actions
        if a.type in (int, float) and a.dest not in RULES
    ]
    assert unchecked == []


def test_workers_are_clamped_with_one_warning(capsys, tmp_path):
    code, _, err = _cli(capsys, _eval(tmp_path / "o", "--workers", "1000"))
    assert code == 0
    warnings = [ln for ln in err.splitlines() if ln.startswith("warning:")]
    assert len(warnings) == 1 and str(os.cpu_count()) in warnings[0]


def test_sample_has_a_stated_maximum(capsys):
    code, out, err = _cli(
        capsys, ["sample", FURNITURE, "--goal", "Chair", "-n", str(10**19), "--json"]
    )
    assert code == 2 and out == "" and f"{MAX_SAMPLES:,}" in err


def test_a_plot_may_join_the_model_folder_it_reads_but_never_replace_it(capsys, tmp_path):
    ds, sk = tmp_path / "ds", tmp_path / "sk"
    assert _run(["dataset", FURNITURE, "--per-goal", "20", "--out", str(ds)], None) == 0
    assert (
        _run(["train", FURNITURE, "--data", str(ds), "--model", "sklearn", "--out", str(sk)], None)
        == 0
    )
    model = (sk / "model.json").read_bytes()
    for _ in range(2):  # the default plot goes beside the model, and may be redrawn
        assert _run(["eval-predictor", FURNITURE, "--data", str(ds), "--model", str(sk)], None) == 0
    assert read_marker(sk)["added"] == {"accuracy_vs_prefix.png": "eval-predictor"}
    capsys.readouterr()
    code, _, err = _cli(
        capsys,
        [
            "eval-predictor",
            FURNITURE,
            "--data",
            str(ds),
            "--model",
            str(sk),
            "--plot",
            str(sk / "model.json"),
        ],
    )
    assert code == 2 and "input" in err and (sk / "model.json").read_bytes() == model


def test_layout_rules_live_in_one_place(tmp_path):
    from cdp_symbolic.layout import build_dir, find_specs, map_spec

    assert find_specs(ROOT / "domains/kitchen") == ROOT / "htn_specs/kitchen"
    assert map_spec(ROOT / "domains/hide_and_seek/crossroad") == (
        ROOT / "htn_specs/hide_and_seek/crossroad.yaml"
    )
    assert build_dir(ROOT / "domains/kitchen") == ROOT / "build/kitchen"
    # outside domains/: beside the domain, never inside the input
    assert build_dir(tmp_path / "mine") == tmp_path / "build" / "mine"
