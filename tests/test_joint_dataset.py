"""``cdp dataset --joint``: human-only sequences from simulated joint episodes, labelled
with the exact joint filter (cdp_symbolic/learning/joint.py)."""

from __future__ import annotations

import json
from fractions import Fraction

import numpy as np
import pytest

from cdp_symbolic.learning.jsonl import DIGITS


def _build(
    dom,
    out,
    workers: int,
    robots=("cdp", "recursive-bayes", "passive"),
    per_goal: int = 9,
    seed: int = 3,
):
    from cdp_symbolic.learning.joint import build_joint_dataset

    return build_joint_dataset(
        dom.task,
        dom.bank,
        out,
        per_goal=per_goal,
        seed=seed,
        domain=dom.name,
        domain_hash="h",
        robots=robots,
        workers=workers,
    )


def _records(path):
    return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()]


@pytest.fixture(scope="module")
def furniture_joint(furniture, tmp_path_factory):
    out = tmp_path_factory.mktemp("joint") / "d"
    return out, _build(furniture, out, workers=1)


def test_bytes_do_not_depend_on_workers(furniture, furniture_joint, tmp_path) -> None:
    out1, card1 = furniture_joint
    card2 = _build(furniture, tmp_path / "d2", workers=2)
    for name in ("train.jsonl", "val.jsonl"):
        assert (out1 / name).read_bytes() == (tmp_path / "d2" / name).read_bytes()
    drop = ("workers", "seconds")
    assert {k: v for k, v in card1.items() if k not in drop} == {
        k: v for k, v in card2.items() if k not in drop
    }


def test_records_name_their_robot_and_cycle_the_mix(furniture, furniture_joint) -> None:
    out, card = furniture_joint
    robots = card["joint"]["robots"]
    assert robots == ["cdp", "recursive-bayes", "passive"]
    records = _records(out / "train.jsonl") + _records(out / "val.jsonl")
    assert len(records) == 9 * len(furniture.bank)
    for r in records:
        assert r["robot"] == robots[r["episode"] % 3]
        assert list(r)[-1] == "posteriors"  # extra keys before it, as the readers expect
        assert r["steps"] == [s for a, s in r["turns"] if a == "human"]
        assert r["turns"][0][0] == "human"
    assert card["joint"]["episodes_per_robot"] == {m: 3 * len(furniture.bank) for m in robots}
    # the robot did something in most episodes: otherwise this is a solo dataset
    assert sum(any(a != "human" and s for a, s in r["turns"]) for r in records) > len(records) / 2


def test_posteriors_are_a_tracker_replay_of_the_joint_episode(furniture, furniture_joint) -> None:
    from cdp_symbolic.inference.tracker import Tracker

    out, _ = furniture_joint
    bank = furniture.bank
    for r in _records(out / "train.jsonl") + _records(out / "val.jsonl"):
        tr = Tracker(furniture.task, bank)
        rows = []
        for agent, step in r["turns"]:
            if step is not None:
                tr.apply(agent, step)
                if agent == "human":
                    rows.append(tr.belief.copy())
        assert len(rows) == len(r["posteriors"])
        for row, stored in zip(rows, r["posteriors"], strict=True):
            assert stored == [float(f"{p:.{DIGITS}g}") for p in row]


def test_joint_posteriors_are_the_exact_filter_with_robot_steps_in_the_done_set(
    furniture, furniture_joint
) -> None:
    """An independent check in exact arithmetic: only human steps are evidence, every
    step (the robot's too) enters the done-set."""
    from cdp_symbolic.inference.belief import update_exact

    out, _ = furniture_joint
    bank = furniture.bank
    for r in _records(out / "train.jsonl")[:15]:
        exact, done, k = [Fraction(1, len(bank))] * len(bank), 0, 0
        for agent, step in r["turns"]:
            if step is None:
                continue
            bit = bank.vocab.index[step]
            if agent == "human":
                exact, _ = update_exact(bank, exact, bit, done)
                np.testing.assert_allclose(
                    r["posteriors"][k], [float(e) for e in exact], rtol=1e-7, atol=1e-12
                )
                k += 1
            done |= 1 << bit


def test_split_is_disjoint_by_human_sequence(furniture, tmp_path) -> None:
    card = _build(furniture, tmp_path / "d", workers=1, per_goal=40, seed=1)
    train = {tuple(r["steps"]) for r in _records(tmp_path / "d" / "train.jsonl")}
    val = {tuple(r["steps"]) for r in _records(tmp_path / "d" / "val.jsonl")}
    assert train and val and not train & val
    assert card["counts"]["train"] + card["counts"]["val"] == 40 * len(furniture.bank)


def test_train_and_eval_predictor_read_it(capsys, root, tmp_path) -> None:
    from cdp_symbolic.cli import _run

    dom = str(root / "domains" / "furniture")
    data, model = tmp_path / "data", tmp_path / "m"
    assert (
        _run(
            [
                "dataset",
                dom,
                "--joint",
                "--per-goal",
                "12",
                "--seed",
                "0",
                "--out",
                str(data),
                "--json",
            ],
            None,
        )
        == 0
    )
    card = json.loads(capsys.readouterr().out)
    assert card["joint"]["robots"] == ["cdp", "recursive-bayes", "passive"]
    assert (
        _run(["train", dom, "--data", str(data), "--model", "ngram", "--out", str(model)], None)
        == 0
    )
    capsys.readouterr()
    assert (
        _run(
            [
                "eval-predictor",
                dom,
                "--data",
                str(data),
                "--model",
                str(model),
                "--no-plot",
                "--json",
            ],
            None,
        )
        == 0
    )
    res = json.loads(capsys.readouterr().out)
    assert res["prefixes"] == card["counts"]["val_prefixes"]


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--robots", "cdp,robbie"], "unknown method 'robbie'"),
        (["--robots", ""], "no robot method given"),
        (["--format", "parquet"], "JSONL only"),
    ],
)
def test_bad_joint_options_exit_2_with_one_line(capsys, root, tmp_path, argv, needle) -> None:
    from cdp_symbolic.cli import _run

    out = tmp_path / "d"
    code = _run(
        ["dataset", str(root / "domains" / "furniture"), "--joint", "--out", str(out), *argv], None
    )
    err = capsys.readouterr().err
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_robots_without_joint_is_refused(capsys, root, tmp_path) -> None:
    from cdp_symbolic.cli import _run

    code = _run(
        [
            "dataset",
            str(root / "domains" / "furniture"),
            "--robots",
            "cdp",
            "--out",
            str(tmp_path / "d"),
        ],
        None,
    )
    assert code == 2 and "--joint" in capsys.readouterr().err


def test_library_refuses_an_unknown_robot(furniture, tmp_path) -> None:
    from cdp_symbolic.errors import CdpInputError

    with pytest.raises(CdpInputError, match="unknown robot method"):
        _build(furniture, tmp_path / "d", workers=1, robots=("cdp", "nope"))
    assert not (tmp_path / "d").exists()
