"""The exact Bayes predictor: the ceiling and the reference of the learned ones (SPEC §3).

``b(g | s_1..s_t)`` under a uniform prior with the rational human model, computed by
:class:`cdp_symbolic.learning.posterior.PosteriorEngine`. Nothing to fit.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cdp_symbolic.learning.posterior import PosteriorEngine
from cdp_symbolic.learning.predictor import Predictor
from cdp_symbolic.learning.sequences import SequenceSet
from cdp_symbolic.policies.bank import PolicyBank

BATCH = 4096


class BayesPredictor(Predictor):
    """Exact posteriors from the policy bank."""

    kind = "bayes"

    def __init__(
        self,
        goals: tuple[str, ...],
        vocab: tuple[str, ...],
        domain_hash: str,
        config: dict[str, Any] | None = None,
        *,
        bank: PolicyBank,
    ) -> None:
        super().__init__(goals, vocab, domain_hash, config)
        self.engine = PosteriorEngine(bank)

    def fit(self, train: SequenceSet, val: SequenceSet | None = None) -> dict[str, Any]:
        self.training = {"sequences": len(train), "seconds": 0.0}
        return self.training

    def prefix_proba(self, seqs: SequenceSet) -> np.ndarray:
        out = np.empty((seqs.num_prefixes, len(self.goals)))
        lens = seqs.lengths
        for start in range(0, len(seqs), BATCH):
            rows = np.arange(start, min(start + BATCH, len(seqs)))
            post = self.engine.posteriors(seqs.padded(self.engine.pad, rows), lens[rows])
            live = np.arange(post.shape[1]) < lens[rows][:, None]
            lo, hi = seqs.offsets[rows[0]], seqs.offsets[rows[-1] + 1]
            out[lo:hi] = post[live]
        return out

    @classmethod
    def from_files(cls, meta: dict[str, Any], folder: Path, bank: Any) -> BayesPredictor:
        return cls(
            tuple(meta["goals"]),
            tuple(meta["vocab"]),
            meta["domain_hash"],
            meta.get("config"),
            bank=bank,
        )
