"""Goal-predictor data and models: exact vectorised posteriors, datasets, predictors, CLI.

Tiny configurations only (the file runs in well under a minute).
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from cdp_symbolic.cli import _run
from cdp_symbolic.compiler.pipeline import load
from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.htn.model import Goal, GoalSet, chain, clique
from cdp_symbolic.inference.belief import uniform, update
from cdp_symbolic.learning import (
    PREDICTORS,
    PosteriorEngine,
    build_dataset,
    domain_hash,
    encode,
    load_predictor,
    predictor_class,
    read_card,
    read_split,
)
from cdp_symbolic.learning.metrics import evaluate, kl, topk_credit
from cdp_symbolic.learning.sampler import sample_batch
from cdp_symbolic.policies import build_bank, enumerate_sequences

ROOT = Path(__file__).resolve().parents[1]
TINY = {
    "transformer": {
        "d_model": 16,
        "layers": 1,
        "heads": 2,
        "ff": 32,
        "max_steps": 4,
        "batch_size": 32,
        "calibration_sequences": 50,
    },
    "sklearn": {"max_prefixes": 2000, "max_iter": 50},
    "ngram": {"n": 2},
    "bayes": None,
}


@pytest.fixture(scope="module")
def kitchen():
    return load(ROOT / "domains" / "kitchen")


@pytest.fixture(scope="module")
def furniture():
    return load(ROOT / "domains" / "furniture")


@pytest.fixture(scope="module")
def kitchen_data(kitchen, tmp_path_factory):
    out = tmp_path_factory.mktemp("kitchen_data")
    build_dataset(
        kitchen.bank, out, per_goal=10, seed=3, domain="kitchen", domain_hash=domain_hash(kitchen)
    )
    return out


def replay(bank, seq):
    """The exact filter of inference.belief, one update per step."""
    b, done, out = uniform(bank), 0, []
    for bit in seq:
        b = update(bank, b, int(bit), done).belief
        done |= 1 << int(bit)
        out.append(b)
    return np.array(out)


def _check_posteriors(bank, seqs, lens):
    post = PosteriorEngine(bank).posteriors(seqs, lens)
    assert np.isfinite(post).all()
    for i in range(len(seqs)):
        if lens[i]:
            np.testing.assert_allclose(
                post[i, : lens[i]], replay(bank, seqs[i, : lens[i]]), rtol=0, atol=1e-12
            )


@pytest.mark.parametrize("name", ["kitchen", "furniture"])
def test_vectorised_posterior_equals_the_bayes_filter(name, kitchen, furniture):
    bank = (kitchen if name == "kitchen" else furniture).bank
    rng = np.random.default_rng(0)
    pad = len(bank.vocab)
    for goal in bank.goals:
        seqs, lens = sample_batch(goal, rng, 4, pad)
        _check_posteriors(bank, seqs, lens)
    # arbitrary sequences: repeats, steps of no goal, inconsistent updates (belief kept)
    seqs = rng.integers(0, pad, (25, 10))
    seqs[0, 3] = seqs[0, 1]
    _check_posteriors(bank, seqs, rng.integers(0, 11, 25))


def test_furniture_needs_the_slow_path(furniture):
    engine = PosteriorEngine(furniture.bank)
    assert all(t is None for t in engine.tables)  # choice + non-interleaving clique


def test_batch_sampler_is_uniform():
    nets = [
        clique(chain("(a)", "(b)"), chain("(c)", "(d)")),
        clique(chain("(a)", "(b)"), "(c)", chain("(d)", "(e)"), interleave=False),
        chain(clique("(a)", "(b)"), clique("(c)", chain("(d)", "(e)"))),
    ]
    rng = np.random.default_rng(1)
    for net in nets:
        g = build_bank(GoalSet((Goal("g", net),)))["g"]
        lang = {tuple(s) for s in enumerate_sequences(g)}
        seqs, _ = sample_batch(g, rng, 6000, len(g.vocab))
        counts = Counter(map(tuple, seqs.tolist()))
        assert set(counts) == lang
        expected = 6000 / len(lang)
        chi2 = sum((c - expected) ** 2 / expected for c in counts.values())
        assert chi2 < 3 * len(lang) + 30


def test_kitchen_samples_are_linearizations(kitchen):
    rng = np.random.default_rng(2)
    for goal in kitchen.bank.goals:
        seqs, lens = sample_batch(goal, rng, 3, len(kitchen.bank.vocab))
        assert all(goal.is_valid(s[:n].tolist()) for s, n in zip(seqs, lens, strict=True))


def test_dataset_is_deterministic_split_and_readable(kitchen, kitchen_data, tmp_path):
    build_dataset(
        kitchen.bank,
        tmp_path,
        per_goal=10,
        seed=3,
        domain="kitchen",
        domain_hash=domain_hash(kitchen),
        workers=2,
    )
    for split in ("train.jsonl", "val.jsonl"):
        assert (tmp_path / split).read_bytes() == (kitchen_data / split).read_bytes()
    card = read_card(kitchen_data)
    # a group split by sequence hash: the shares are 80/20 in expectation, not per goal
    counts = card["counts"]
    assert counts["train"] + counts["val"] == 300 and 30 <= counts["val"] <= 90
    assert all(
        c["train"] + c["val"] == 10 and c["distinct"] + c["duplicates"] == 10
        for c in counts["per_goal"].values()
    )
    assert counts["distinct"] == sum(c["distinct"] for c in counts["per_goal"].values())
    assert card["domain_hash"] == domain_hash(kitchen) and card["goals"] == list(kitchen.bank.names)
    first = json.loads((kitchen_data / "train.jsonl").read_text().splitlines()[0])
    assert list(first) == ["goal", "steps", "posteriors"]
    val = read_split(kitchen_data, "val", dtype=np.float64)
    assert len(val) == counts["val"] and val.posteriors.shape == (val.num_prefixes, 30)
    exact = predictor_class("bayes")(
        kitchen.bank.names, kitchen.bank.vocab.steps, "", bank=kitchen.bank
    ).prefix_proba(val)
    np.testing.assert_allclose(val.posteriors, exact, rtol=1e-7, atol=1e-12)
    # the val split is made of whole sequences, disjoint from train by sample
    assert (val.posteriors[val.offsets[1:] - 1, val.goal] > 0).all()
    seeds = read_split(kitchen_data, "train", posteriors=False)
    assert seeds.posteriors is None and len(seeds) == counts["train"]


def test_parquet_roundtrip(furniture, tmp_path):
    import pyarrow  # noqa: F401 - a dev dependency: the parquet path is always tested

    from cdp_symbolic.learning import Format

    build_dataset(
        furniture.bank,
        tmp_path / "pq",
        per_goal=10,
        seed=0,
        domain="furniture",
        domain_hash="h",
        fmt=Format.PARQUET,
    )
    build_dataset(
        furniture.bank, tmp_path / "js", per_goal=10, seed=0, domain="furniture", domain_hash="h"
    )
    a, b = read_split(tmp_path / "pq", "train"), read_split(tmp_path / "js", "train")
    assert (a.tokens == b.tokens).all() and (a.goal == b.goal).all()
    np.testing.assert_allclose(a.posteriors, b.posteriors, rtol=1e-6)


@pytest.mark.parametrize("kind", sorted(PREDICTORS))
def test_predictor_interface_and_roundtrip(kind, kitchen, furniture, kitchen_data, tmp_path):
    bank = kitchen.bank
    extra = {"bank": bank} if kind == "bayes" else {}
    model = predictor_class(kind)(
        bank.names, bank.vocab.steps, domain_hash(kitchen), TINY[kind], **extra
    )
    train = read_split(kitchen_data, "train", posteriors=kind == "transformer")
    val = read_split(kitchen_data, "val", posteriors=False)
    model.fit(train, val)
    seqs = [val.steps(0)[:4], val.steps(1), []]
    p = model.predict_proba(seqs)
    assert p.shape == (3, 30) and np.allclose(p.sum(axis=1), 1.0)
    assert np.allclose(p[2], 1 / 30)
    model.save(tmp_path / "m")
    again = load_predictor(tmp_path / "m", kitchen)
    np.testing.assert_allclose(again.predict_proba(seqs), p, rtol=1e-5, atol=1e-7)
    with pytest.raises(CdpInputError, match="another domain"):
        load_predictor(tmp_path / "m", furniture)
    with pytest.raises(CdpInputError, match="unknown step"):
        again.predict_proba([["(no such step)"]])


def test_bayes_predictor_matches_the_filter(kitchen):
    pred = load_predictor("bayes", kitchen)
    rng = np.random.default_rng(5)
    seq, _ = sample_batch(kitchen.bank.goals[7], rng, 1, len(kitchen.bank.vocab))
    names = [kitchen.bank.vocab.steps[b] for b in seq[0]]
    got = pred.predict_proba([names[:k] for k in range(1, len(names) + 1)])
    np.testing.assert_allclose(got, replay(kitchen.bank, seq[0]), atol=1e-12)
    assert pred.prefix_proba(encode([names], kitchen.bank.vocab.steps)).shape == (len(names), 30)


def test_metrics_ties_and_bayes_ceiling():
    proba = np.array([[0.5, 0.5, 0.0], [0.2, 0.3, 0.5], [1 / 3, 1 / 3, 1 / 3]])
    truth = np.array([1, 2, 0])
    assert topk_credit(proba, truth, 1).tolist() == pytest.approx([0.5, 1.0, 1 / 3])
    assert topk_credit(proba, truth, 2).tolist() == pytest.approx([1.0, 1.0, 2 / 3])
    assert kl(proba, proba) == pytest.approx([0, 0, 0])
    r = evaluate(proba, truth, proba, np.array([1, 1, 2]))
    assert r["accuracy_top1"] == r["bayes_accuracy_top1"] and r["kl_to_bayes"] == 0
    assert [x["prefix_length"] for x in r["by_prefix_length"]] == [1, 2]


def test_learning_does_not_import_torch():
    code = (
        "import sys, cdp_symbolic, cdp_symbolic.learning, cdp_symbolic.commands.train, "
        "cdp_symbolic.commands.eval_predictor, cdp_symbolic.commands.dataset; "
        "print('torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_cli_dataset_train_eval(tmp_path, capsys):
    dom = str(ROOT / "domains" / "furniture")
    data, model = tmp_path / "d", tmp_path / "m"
    assert _run(["dataset", dom, "--per-goal", "20", "--out", str(data), "--json"], None) == 0
    card = json.loads(capsys.readouterr().out)
    counts = card["counts"]  # split by sequence hash: 20 % in expectation, 17 here
    assert counts["train"] + counts["val"] == 60 and 0 < counts["val"] < 30
    assert len((data / "val.jsonl").read_text().splitlines()) == counts["val"]
    assert (
        _run(["train", dom, "--data", str(data), "--model", "ngram", "--out", str(model)], None)
        == 0
    )
    capsys.readouterr()
    assert (
        _run(["eval-predictor", dom, "--data", str(data), "--model", str(model), "--json"], None)
        == 0
    )
    res = json.loads(capsys.readouterr().out)
    for key in (
        "accuracy_top1",
        "accuracy_top3",
        "nll",
        "ece",
        "bayes_accuracy_top1",
        "kl_to_bayes",
    ):
        assert key in res
    assert Path(res["plot"]).is_file()
    assert _run(["eval-predictor", dom, "--data", str(data), "--model", "bayes"], None) == 0
    assert "exact Bayes" in capsys.readouterr().out
    # bad input: exit 2 with a message, no traceback
    assert (
        _run(["eval-predictor", dom, "--data", str(tmp_path / "none"), "--model", "bayes"], None)
        == 2
    )
    kitchen = str(ROOT / "domains" / "kitchen")
    assert (
        _run(
            [
                "train",
                kitchen,
                "--data",
                str(data),
                "--model",
                "ngram",
                "--out",
                str(tmp_path / "x"),
            ],
            None,
        )
        == 2
    )
    assert "another domain" in capsys.readouterr().err
    assert _run(["dataset", dom, "--per-goal", "0", "--out", str(tmp_path / "y")], None) == 2


def test_parquet_without_pyarrow_is_an_input_error(furniture, tmp_path, monkeypatch):
    from cdp_symbolic.learning import Format

    monkeypatch.setitem(sys.modules, "pyarrow", None)  # import pyarrow -> ImportError
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    with pytest.raises(CdpInputError, match="needs pyarrow"):
        build_dataset(
            furniture.bank,
            tmp_path,
            per_goal=5,
            seed=0,
            domain="furniture",
            domain_hash="h",
            fmt=Format.PARQUET,
        )
