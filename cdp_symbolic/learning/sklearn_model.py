"""The scikit-learn baseline: multinomial logistic regression on prefix features.

Features of a prefix ``s_1..s_t``: which steps are done (bag of steps), the last step
(one-hot) and the prefix length t (one-hot, capped). Trained with hard labels (the
sampled goal) on a seeded subsample of the training prefixes. The fitted
coefficients are stored as ``weights.npz`` and applied with numpy, so loading a
model unpickles nothing.
"""

from __future__ import annotations

import io
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from scipy import sparse

from cdp_symbolic.learning.predictor import Predictor, merge_config
from cdp_symbolic.learning.sequences import SequenceSet


def features(seqs: SequenceSet, rows: np.ndarray, max_len: int) -> sparse.csr_matrix:
    """(len(rows), 2V + max_len + 1) CSR features of the prefix rows ``rows``."""
    v = len(seqs.vocab)
    rows = np.asarray(rows, dtype=np.int64)
    seq_of = np.searchsorted(seqs.offsets, rows, side="right") - 1
    start = seqs.offsets[seq_of]
    k = rows - start + 1  # prefix lengths
    bag_cols = seqs.tokens[np.repeat(start, k) + _ranges(k)]
    last_cols = v + seqs.tokens[rows]
    len_cols = 2 * v + np.minimum(k, max_len)
    n = len(rows)
    indptr = np.concatenate([[0], np.cumsum(k + 2)])
    cols = np.empty(int(indptr[-1]), dtype=np.int64)
    pos_bag = np.repeat(indptr[:-1], k) + _ranges(k)
    cols[pos_bag] = bag_cols
    cols[indptr[1:] - 2] = last_cols
    cols[indptr[1:] - 1] = len_cols
    data = np.ones(len(cols))
    return sparse.csr_matrix((data, cols, indptr), shape=(n, 2 * v + max_len + 1))


def _ranges(k: np.ndarray) -> np.ndarray:
    """concatenate(arange(x) for x in k), vectorised."""
    total = int(k.sum())
    return np.arange(total) - np.repeat(np.cumsum(k) - k, k)


class SklearnPredictor(Predictor):
    """Logistic regression on bag-of-steps + last step + position features."""

    kind = "sklearn"

    def __init__(
        self,
        goals: tuple[str, ...],
        vocab: tuple[str, ...],
        domain_hash: str,
        config: dict[str, Any] | None = None,
    ) -> None:
        config = merge_config(
            {
                "C": 10.0,
                "max_prefixes": 300_000,
                "max_iter": 300,
                "tol": 1e-4,
                "seed": 0,
                "max_len": 64,
            },
            config,
        )
        super().__init__(goals, vocab, domain_hash, config)
        self.coef: np.ndarray | None = None  # (G, F)
        self.intercept: np.ndarray | None = None  # (G,)

    def fit(self, train: SequenceSet, val: SequenceSet | None = None) -> dict[str, Any]:
        from sklearn.exceptions import ConvergenceWarning
        from sklearn.linear_model import LogisticRegression
        from threadpoolctl import threadpool_limits

        t0 = time.perf_counter()
        cfg = self.config
        rng = np.random.default_rng(int(cfg["seed"]))
        n = train.num_prefixes
        rows = np.sort(rng.choice(n, size=min(n, int(cfg["max_prefixes"])), replace=False))
        x = features(train, rows, int(cfg["max_len"]))
        y = train.prefix_goal()[rows]
        clf = LogisticRegression(
            C=float(cfg["C"]), max_iter=int(cfg["max_iter"]), tol=float(cfg["tol"])
        )
        # one BLAS thread: L-BFGS on ~10^4 parameters is several times slower with two
        with threadpool_limits(1), warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            clf.fit(x, y)
        g = len(self.goals)
        self.coef = np.zeros((g, x.shape[1]))
        self.intercept = np.full(g, -1e9)  # goals absent from the sample: probability ~0
        self.coef[clf.classes_] = (
            clf.coef_ if len(clf.classes_) > 2 else np.vstack([-clf.coef_[0] / 2, clf.coef_[0] / 2])
        )
        self.intercept[clf.classes_] = (
            clf.intercept_
            if len(clf.classes_) > 2
            else np.array([-clf.intercept_[0] / 2, clf.intercept_[0] / 2])
        )
        self.training = {
            "prefixes": len(rows),
            "iterations": int(np.max(clf.n_iter_)),
            "converged": bool(np.max(clf.n_iter_) < int(cfg["max_iter"])),
            "seconds": round(time.perf_counter() - t0, 3),
        }
        return self.training

    def prefix_proba(self, seqs: SequenceSet) -> np.ndarray:
        if self.coef is None or self.intercept is None:
            raise ValueError("the sklearn model is not fitted")
        out = np.empty((seqs.num_prefixes, len(self.goals)))
        for lo in range(0, seqs.num_prefixes, 1 << 17):
            rows = np.arange(lo, min(lo + (1 << 17), seqs.num_prefixes))
            z = features(seqs, rows, int(self.config["max_len"])) @ self.coef.T + self.intercept
            z -= z.max(axis=1, keepdims=True)
            e = np.exp(z)
            out[rows] = e / e.sum(axis=1, keepdims=True)
        return out

    def weights(self) -> dict[str, bytes]:
        buf = io.BytesIO()
        np.savez_compressed(buf, coef=self.coef, intercept=self.intercept)
        return {"weights.npz": buf.getvalue()}

    @classmethod
    def from_files(cls, meta: dict[str, Any], folder: Path, bank: Any) -> SklearnPredictor:
        m = cls(tuple(meta["goals"]), tuple(meta["vocab"]), meta["domain_hash"], meta["config"])
        with np.load(folder / "weights.npz", allow_pickle=False) as z:
            m.coef, m.intercept = z["coef"], z["intercept"]
        m.training = meta.get("training", {})
        return m

    def check_loaded(self) -> None:
        g = len(self.goals)
        f = 2 * len(self.vocab) + int(self.config["max_len"]) + 1
        _check_array("coef", self.coef, (g, f))
        _check_array("intercept", self.intercept, (g,))


def _check_array(name: str, a: Any, shape: tuple[int, ...]) -> None:
    """``a`` is a float array of ``shape`` with finite values, or ``ValueError``."""
    if not isinstance(a, np.ndarray) or a.dtype.kind not in "fiu":
        raise ValueError(f"weights.npz: {name} is not a numeric array")
    if a.shape != shape:
        raise ValueError(f"weights.npz: {name} has shape {a.shape}, expected {shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"weights.npz: {name} holds non-finite values (NaN or infinity)")
