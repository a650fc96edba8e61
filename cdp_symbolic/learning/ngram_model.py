"""The n-gram goal predictor: a class-conditional n-gram model of the steps.

The paper's n-gram model counts which step follows a context of n previous steps
(:class:`cdp_symbolic.inference.ngram.NGramModel`). Counted per goal, the same counts
give ``P_g(s_t | s_{t-n}..s_{t-1})`` and, by Bayes' rule with a uniform prior, a
goal distribution ``b(g | s_1..s_t) ~ prod_t P_g(s_t | context)``. Unseen contexts
back off smoothly (interpolated Dirichlet smoothing down to the uniform step
distribution), so no goal ever gets exactly 0. Contexts before the start are padded
with a begin-of-sequence symbol. Counting and lookup are vectorised over integer keys.
"""

from __future__ import annotations

import io
import time
from pathlib import Path
from typing import Any

import numpy as np

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.learning.predictor import Predictor, merge_config
from cdp_symbolic.learning.sequences import SequenceSet

CHUNK = 1 << 16  # sequences per prediction block


def _context_keys(seqs: SequenceSet, n: int, base: int) -> list[np.ndarray]:
    """Per order k = 0..n, the (total,) key of the k steps before each position."""
    bos = base - 1
    t = seqs.prefix_length() - 1
    keys = [np.zeros(seqs.num_prefixes, dtype=np.int64)]
    pos = np.arange(seqs.num_prefixes)
    for j in range(1, n + 1):
        prev = np.where(t >= j, seqs.tokens[np.maximum(pos - j, 0)], bos).astype(np.int64)
        keys.append(keys[-1] * base + prev)
    return keys


class NGramPredictor(Predictor):
    """Counts of (context, step) per goal, smoothed by back-off interpolation."""

    kind = "ngram"

    def __init__(
        self,
        goals: tuple[str, ...],
        vocab: tuple[str, ...],
        domain_hash: str,
        config: dict[str, Any] | None = None,
    ) -> None:
        config = merge_config({"n": 1, "alpha": 1.0}, config)
        super().__init__(goals, vocab, domain_hash, config)
        self.n, self.alpha = int(config["n"]), float(config["alpha"])
        self.base = len(vocab) + 1
        if self.n < 0 or self.alpha <= 0:
            raise CdpInputError("expected n >= 0 and alpha > 0", path="--ngram-n")
        if len(goals) * float(self.base) ** (self.n + 1) >= 2.0**62:
            raise CdpInputError(
                f"n = {self.n} is too large for {len(vocab)} steps", path="--ngram-n"
            )
        self.tables: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []

    def fit(self, train: SequenceSet, val: SequenceSet | None = None) -> dict[str, Any]:
        t0 = time.perf_counter()
        g = len(self.goals)
        goal = train.prefix_goal().astype(np.int64)
        self.tables = []
        for ctx in _context_keys(train, self.n, self.base):
            full = ctx * self.base + train.tokens
            self.tables.append((*_count(full, goal, g), *_count(ctx, goal, g)))
        self.training = {
            "sequences": len(train),
            "prefixes": train.num_prefixes,
            "seconds": round(time.perf_counter() - t0, 3),
        }
        return self.training

    def _log_step(self, keys: list[np.ndarray], tokens: np.ndarray) -> np.ndarray:
        """(N, G) log P_g(s_t | context) by interpolated back-off."""
        p = np.full((len(tokens), len(self.goals)), 1.0 / (self.base - 1))
        for ctx, (fk, fc, ck, cc) in zip(keys, self.tables, strict=True):
            num = _lookup(fk, fc, ctx * self.base + tokens)
            den = _lookup(ck, cc, ctx)
            p = (num + self.alpha * p) / (den + self.alpha)
        return np.log(p)

    def prefix_proba(self, seqs: SequenceSet) -> np.ndarray:
        if not self.tables:
            raise CdpInputError("the n-gram model is not fitted", path="<model>")
        keys = _context_keys(seqs, self.n, self.base)
        out = np.empty((seqs.num_prefixes, len(self.goals)))
        for start in range(0, len(seqs), CHUNK):
            stop = min(start + CHUNK, len(seqs))
            lo, hi = int(seqs.offsets[start]), int(seqs.offsets[stop])
            if hi == lo:
                continue
            logp = self._log_step([k[lo:hi] for k in keys], seqs.tokens[lo:hi].astype(np.int64))
            cum = np.cumsum(logp, axis=0)
            first = seqs.offsets[start:stop] - lo
            base = np.where(first[:, None] > 0, cum[np.maximum(first - 1, 0)], 0.0)
            cum -= np.repeat(base, seqs.lengths[start:stop], axis=0)
            cum -= cum.max(axis=1, keepdims=True)
            e = np.exp(cum)
            out[lo:hi] = e / e.sum(axis=1, keepdims=True)
        return out

    def weights(self) -> dict[str, bytes]:
        arrays = {
            f"{name}{k}": a
            for k, tab in enumerate(self.tables)
            for name, a in zip(
                ("full_keys", "full_counts", "ctx_keys", "ctx_counts"), tab, strict=True
            )
        }
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        return {"weights.npz": buf.getvalue()}

    @classmethod
    def from_files(cls, meta: dict[str, Any], folder: Path, bank: Any) -> NGramPredictor:
        m = cls(tuple(meta["goals"]), tuple(meta["vocab"]), meta["domain_hash"], meta["config"])
        with np.load(folder / "weights.npz", allow_pickle=False) as z:
            m.tables = [
                tuple(
                    z[f"{name}{k}"]
                    for name in ("full_keys", "full_counts", "ctx_keys", "ctx_counts")
                )
                for k in range(m.n + 1)
            ]
        m.training = meta.get("training", {})
        return m

    def check_loaded(self) -> None:
        g = len(self.goals)
        for k, (fk, fc, ck, cc) in enumerate(self.tables):
            for keys, counts, what in ((fk, fc, "full"), (ck, cc, "ctx")):
                if keys.ndim != 1 or keys.dtype.kind not in "iu":
                    raise ValueError(f"weights.npz: {what}_keys{k} is not a 1-d integer array")
                if len(keys) > 1 and not (np.diff(keys) > 0).all():
                    raise ValueError(f"weights.npz: {what}_keys{k} is not sorted")
                if counts.dtype.kind not in "fiu" or counts.shape != (len(keys), g):
                    raise ValueError(
                        f"weights.npz: {what}_counts{k} has shape {counts.shape}, "
                        f"expected ({len(keys)}, {g})"
                    )
                if not (np.isfinite(counts).all() and (counts >= 0).all()):
                    raise ValueError(
                        f"weights.npz: {what}_counts{k} holds negative or non-finite counts"
                    )


def _count(keys: np.ndarray, goal: np.ndarray, g: int) -> tuple[np.ndarray, np.ndarray]:
    """Sorted unique keys and their (U, G) counts per goal."""
    uniq, inv = np.unique(keys, return_inverse=True)
    counts = np.bincount(inv * g + goal, minlength=len(uniq) * g).reshape(len(uniq), g)
    return uniq, counts.astype(np.float32)


def _lookup(keys: np.ndarray, counts: np.ndarray, query: np.ndarray) -> np.ndarray:
    """(N, G) counts of each query key (0 when unseen)."""
    idx = np.searchsorted(keys, query)
    idx = np.minimum(idx, len(keys) - 1)
    hit = keys[idx] == query if len(keys) else np.zeros(len(query), dtype=bool)
    out = np.zeros((len(query), counts.shape[1]))
    out[hit] = counts[idx[hit]]
    return out
