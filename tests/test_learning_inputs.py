"""Datasets and models are inputs: verified against their marker's sha256 and the
card's counts, validated on load (shapes, finite values), and any problem is one
line with exit 2. A NaN prediction is never correct (learning/metrics.py).
"""

from __future__ import annotations

import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from cdp_symbolic.artifacts import MARKER, file_sha256
from cdp_symbolic.cli import _run
from cdp_symbolic.learning.metrics import ece, evaluate, kl, nll, topk_credit

ROOT = Path(__file__).resolve().parent.parent
FURNITURE = str(ROOT / "domains" / "furniture")


def _cli(capsys, argv):
    code = _run(argv, None)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _one_error_line(err: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "error" in lines[0] and "Traceback" not in err, err


def _rerecord(folder: Path, name: str) -> None:
    """Make the marker agree with an edited file, so the deeper check is what speaks."""
    marker = json.loads((folder / MARKER).read_text())
    marker["sha256"][name] = file_sha256(folder / name)
    (folder / MARKER).write_text(json.dumps(marker))


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A furniture dataset (JSONL and Parquet) and a trained sklearn model."""
    base = tmp_path_factory.mktemp("learn")
    ds, pq, sk = base / "ds", base / "pq", base / "sk"
    assert _run(["dataset", FURNITURE, "--per-goal", "30", "--out", str(ds)], None) == 0
    argv = ["dataset", FURNITURE, "--per-goal", "30", "--format", "parquet", "--out", str(pq)]
    assert _run(argv, None) == 0
    argv = ["train", FURNITURE, "--data", str(ds), "--model", "sklearn", "--out", str(sk)]
    assert _run(argv, None) == 0
    return base


def _copy(made: Path, name: str, tmp_path: Path) -> Path:
    dest = tmp_path / name
    shutil.copytree(made / name, dest)
    return dest


def _train(data: Path, out: Path) -> list[str]:
    return ["train", FURNITURE, "--data", str(data), "--model", "ngram", "--out", str(out)]


def _eval_predictor(data: Path, model: Path) -> list[str]:
    return ["eval-predictor", FURNITURE, "--data", str(data), "--model", str(model), "--no-plot"]


# --- datasets ----------------------------------------------------------------------------


def test_a_cut_train_file_is_refused(capsys, made, tmp_path):
    ds = _copy(made, "ds", tmp_path)
    lines = (ds / "train.jsonl").read_bytes().splitlines(keepends=True)
    (ds / "train.jsonl").write_bytes(b"".join(lines[: len(lines) // 2]))  # at a line boundary
    code, _, err = _cli(capsys, _train(ds, tmp_path / "m"))
    assert code == 2 and not (tmp_path / "m").exists()
    _one_error_line(err)
    assert "train.jsonl" in err and "sha256" in err
    _rerecord(ds, "train.jsonl")  # the marker agrees: the card's counts still do not
    code, _, err = _cli(capsys, _train(ds, tmp_path / "m"))
    assert code == 2 and not (tmp_path / "m").exists()
    _one_error_line(err)
    assert f"holds {len(lines) // 2} records" in err


def test_an_edited_card_is_refused(capsys, made, tmp_path):
    ds = _copy(made, "ds", tmp_path)
    card = json.loads((ds / "dataset.json").read_text())
    card["counts"]["train"] = "many"
    (ds / "dataset.json").write_text(json.dumps(card))
    code, _, err = _cli(capsys, _train(ds, tmp_path / "m"))
    assert code == 2 and "dataset.json" in err and "sha256" in err
    _one_error_line(err)
    _rerecord(ds, "dataset.json")
    code, _, err = _cli(capsys, _train(ds, tmp_path / "m"))
    assert code == 2 and "wrong type" in err
    _one_error_line(err)


def test_a_truncated_parquet_is_one_line(capsys, made, tmp_path):
    pq = _copy(made, "pq", tmp_path)
    data = (pq / "train.parquet").read_bytes()
    (pq / "train.parquet").write_bytes(data[: len(data) // 2])
    _rerecord(pq, "train.parquet")
    code, _, err = _cli(capsys, _train(pq, tmp_path / "m"))
    assert code == 2 and "train.parquet" in err
    _one_error_line(err)


# --- models ------------------------------------------------------------------------------


def _weights(sk: Path) -> dict[str, np.ndarray]:
    with np.load(sk / "weights.npz") as z:
        return {k: z[k] for k in z.files}


def _save_weights(sk: Path, **arrays: np.ndarray) -> None:
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    (sk / "weights.npz").write_bytes(buf.getvalue())


def test_the_model_loads_and_scores_below_its_ceiling(capsys, made):
    code, out, err = _cli(capsys, [*_eval_predictor(made / "ds", made / "sk"), "--json"])
    assert code == 0, err
    res = json.loads(out)
    assert res["invalid_predictions"] == 0
    assert res["accuracy_top1"] <= res["bayes_accuracy_top1"] + 1e-9


@pytest.mark.parametrize("damage", ["nan", "inf", "shape", "truncate", "missing-array"])
def test_a_broken_model_is_refused_on_load(capsys, made, tmp_path, damage):
    sk = _copy(made, "sk", tmp_path)
    w = _weights(sk)
    if damage == "nan":
        w["coef"][0, 0] = np.nan
        _save_weights(sk, **w)
    elif damage == "inf":
        w["intercept"][1] = np.inf
        _save_weights(sk, **w)
    elif damage == "shape":
        _save_weights(sk, coef=w["coef"][:, :-1], intercept=w["intercept"])
    elif damage == "missing-array":
        _save_weights(sk, coef=w["coef"])
    else:
        data = (sk / "weights.npz").read_bytes()
        (sk / "weights.npz").write_bytes(data[: len(data) // 2])
    code, _, err = _cli(capsys, _eval_predictor(made / "ds", sk))
    assert code == 2 and "weights.npz" in err and "sha256" in err  # the marker notices
    _one_error_line(err)
    _rerecord(sk, "weights.npz")  # and without it, the load's own checks do
    code, _, err = _cli(capsys, _eval_predictor(made / "ds", sk))
    assert code == 2 and "broken model files" in err, err
    _one_error_line(err)
    expected = {"nan": "non-finite", "inf": "non-finite", "shape": "shape"}.get(damage, "")
    assert expected in err


def test_a_broken_ngram_table_is_refused(capsys, made, tmp_path):
    ng = tmp_path / "ng"
    assert _run(_train(made / "ds", ng), None) == 0
    w = _weights(ng)
    w["full_counts0"][0, 0] = -1.0
    _save_weights(ng, **w)
    _rerecord(ng, "weights.npz")
    code, _, err = _cli(capsys, _eval_predictor(made / "ds", ng))
    assert code == 2 and "negative or non-finite" in err
    _one_error_line(err)


# --- the metric --------------------------------------------------------------------------


def test_a_nan_prediction_is_never_correct():
    truth = np.array([0, 1, 2, 0])
    good = np.array([[0.5, 0.5, 0.0], [0.0, 1.0, 0.0], [0.2, 0.3, 0.5], [1 / 3, 1 / 3, 1 / 3]])
    nan = good.copy()
    nan[1:] = np.nan  # a model with a NaN weight: every row NaN
    assert topk_credit(good, truth, 1).tolist() == pytest.approx([0.5, 1.0, 1.0, 1 / 3])
    assert topk_credit(nan, truth, 1).tolist() == pytest.approx([0.5, 0.0, 0.0, 0.0])
    assert topk_credit(nan, truth, 3).tolist() == pytest.approx([1.0, 0.0, 0.0, 0.0])
    neg = good.copy()
    neg[2] = [0.9, -0.4, 0.5]
    assert topk_credit(neg, truth, 1)[2] == 0.0
    assert nll(nan, truth)[1:].tolist() == pytest.approx([-np.log(1e-12)] * 3)
    assert np.isfinite(kl(good, nan)).all() and np.isfinite(ece(nan, truth))
    res = evaluate(nan, truth, good, np.array([1, 2, 3, 4]))
    assert res["invalid_predictions"] == 3
    assert res["accuracy_top1"] == pytest.approx(0.5 / 4)
    assert res["accuracy_top1"] <= res["bayes_accuracy_top1"]
    assert res["agreement_with_bayes_top1"] == pytest.approx(1 / 4)
    assert all(np.isfinite(v) for k, v in res.items() if isinstance(v, float))


def test_a_transformer_with_a_nan_weight_or_bad_temperature_is_refused():
    torch = pytest.importorskip("torch")
    from cdp_symbolic.learning.transformer import TransformerPredictor

    m = TransformerPredictor(("a", "b"), ("x", "y", "z"), "h", {"layers": 1, "d_model": 8})
    m.check_loaded()
    m.temperature = 0.0
    with pytest.raises(ValueError, match="temperature"):
        m.check_loaded()
    m.temperature = 1.0
    with torch.no_grad():
        next(iter(m.net.parameters())).view(-1)[0] = float("nan")
    with pytest.raises(ValueError, match="non-finite"):
        m.check_loaded()
