"""The paper's goal-prediction transformer (Sec. 4.3.1): 4 layers, 8 heads.

A causal transformer encoder over step tokens: the output at position t is the goal
distribution after the prefix ``s_1..s_t``, so one pass scores every prefix. Trained
with cross-entropy on soft labels (the exact Bayes posterior of each prefix, stored in
the dataset) or hard labels (the sampled goal), AdamW with warm-up and cosine decay.
A temperature fitted on the validation split (minimum NLL of the true goal) scales
the logits. Weights are saved as a state dict and loaded with ``weights_only=True``.

This is the only module that imports torch.
"""

from __future__ import annotations

import io
import logging
import math
import pickle
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.learning.predictor import Predictor, merge_config
from cdp_symbolic.learning.sequences import SequenceSet

log = logging.getLogger("cdp_symbolic.learning")

DEFAULTS: dict[str, Any] = {
    "d_model": 128,
    "layers": 4,
    "heads": 8,
    "ff": 256,
    "dropout": 0.0,
    "epochs": 1.0,
    "batch_size": 256,
    "lr": 1e-3,
    "weight_decay": 0.01,
    "warmup": 100,
    "labels": "soft",
    "max_steps": None,
    "time_limit": None,
    "seed": 0,
    "calibration_sequences": 20_000,
}


class GoalTransformer(nn.Module):
    """Step embeddings + learned positions -> causal encoder -> goal logits per position."""

    def __init__(
        self,
        vocab_size: int,
        n_goals: int,
        max_len: int,
        d_model: int,
        heads: int,
        layers: int,
        ff: int,
        dropout: float,
    ) -> None:
        super().__init__()
        self.tok = nn.Embedding(vocab_size + 1, d_model, padding_idx=0)  # 0 = padding
        self.pos = nn.Embedding(max_len, d_model)
        layer = nn.TransformerEncoderLayer(
            d_model, heads, ff, dropout, batch_first=True, norm_first=True
        )
        self.encoder = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        self.norm = nn.LayerNorm(d_model)
        self.head = nn.Linear(d_model, n_goals)

    def forward(self, tokens: torch.Tensor) -> torch.Tensor:
        t = tokens.shape[1]
        mask = nn.Transformer.generate_square_subsequent_mask(t, device=tokens.device)
        x = self.tok(tokens) + self.pos(torch.arange(t, device=tokens.device))
        # padding sits after each sequence, so the causal mask already hides it
        x = self.encoder(x, mask=mask, is_causal=True)
        return self.head(self.norm(x))


def _batch(seqs: SequenceSet, rows: np.ndarray, soft: bool) -> tuple[torch.Tensor, ...]:
    """tokens (B, L) with step i as i + 1, the live mask (B, L), and the targets."""
    tokens = seqs.padded(pad=-1, rows=rows) + 1
    live = tokens > 0
    if soft:
        if seqs.posteriors is None:
            raise CdpInputError("soft labels need the dataset's posteriors", param="labels")
        target = np.zeros((*tokens.shape, len(seqs.goals)), dtype=np.float32)
        idx = seqs.offsets[rows][:, None] + np.arange(tokens.shape[1])
        target[live] = seqs.posteriors[idx[live]]
        tgt = torch.from_numpy(target)
    else:
        tgt = torch.from_numpy(
            np.repeat(seqs.goal[rows][:, None], tokens.shape[1], 1).astype(np.int64)
        )
    return torch.from_numpy(tokens), torch.from_numpy(live), tgt


def _epoch_batches(lengths: np.ndarray, bs: int, rng: np.random.Generator) -> list[np.ndarray]:
    """One epoch of batches: a random order, sorted by length within windows of 32
    batches (less padding), the batches themselves in random order."""
    order = rng.permutation(len(lengths))
    batches = []
    window = 32 * bs
    for lo in range(0, len(order), window):
        w = order[lo : lo + window]
        w = w[np.argsort(lengths[w], kind="stable")]
        batches += [np.sort(w[i : i + bs]) for i in range(0, len(w), bs)]
    return [batches[i] for i in rng.permutation(len(batches))]


class TransformerPredictor(Predictor):
    """The transformer behind the common predictor interface."""

    kind = "transformer"

    def __init__(
        self,
        goals: tuple[str, ...],
        vocab: tuple[str, ...],
        domain_hash: str,
        config: dict[str, Any] | None = None,
    ) -> None:
        config = merge_config(DEFAULTS, config)
        config.setdefault("max_len", len(vocab) + 1)  # distinct steps bound a human sequence
        super().__init__(goals, vocab, domain_hash, config)
        c = self.config
        if c["labels"] not in ("soft", "hard"):
            raise CdpInputError(f"unknown labels {c['labels']!r}", param="labels")
        if c["d_model"] % c["heads"]:
            raise CdpInputError("--d-model must be a multiple of --heads", param="heads")
        torch.manual_seed(int(c["seed"]))
        self.net = GoalTransformer(
            len(vocab),
            len(goals),
            int(c["max_len"]),
            int(c["d_model"]),
            int(c["heads"]),
            int(c["layers"]),
            int(c["ff"]),
            float(c["dropout"]),
        )
        self.temperature = 1.0

    def fit(self, train: SequenceSet, val: SequenceSet | None = None) -> dict[str, Any]:
        c = self.config
        soft = c["labels"] == "soft"
        torch.manual_seed(int(c["seed"]))
        rng = np.random.default_rng(int(c["seed"]))
        bs = int(c["batch_size"])
        per_epoch = math.ceil(len(train) / bs)
        total = int(math.ceil(float(c["epochs"]) * per_epoch))
        if c["max_steps"] is not None:
            total = min(total, int(c["max_steps"]))
        opt = torch.optim.AdamW(
            self.net.parameters(), lr=float(c["lr"]), weight_decay=float(c["weight_decay"])
        )
        warm = max(1, min(int(c["warmup"]), total // 10 + 1))
        sched = torch.optim.lr_scheduler.LambdaLR(
            opt,
            lambda s: (
                min(1.0, (s + 1) / warm) * 0.5 * (1 + math.cos(math.pi * min(1.0, s / total)))
            ),
        )
        limit = c["time_limit"]
        t0 = time.perf_counter()
        self.net.train()
        step, seen, losses, queue = 0, 0, [], []
        while step < total:
            if not queue:
                queue = _epoch_batches(train.lengths, bs, rng)
            rows = queue.pop()
            tokens, live, tgt = _batch(train, rows, soft)
            seen += len(rows)
            logits = self.net(tokens)[live]
            if soft:
                loss = -(tgt[live] * torch.log_softmax(logits, -1)).sum(-1).mean()
            else:
                loss = nn.functional.cross_entropy(logits, tgt[live])
            opt.zero_grad(set_to_none=True)
            loss.backward()
            nn.utils.clip_grad_norm_(self.net.parameters(), 1.0)
            opt.step()
            sched.step()
            losses.append(loss.item())
            step += 1
            if step % 100 == 0:
                log.info(
                    "step %d/%d loss %.4f %.1f s",
                    step,
                    total,
                    np.mean(losses[-100:]),
                    time.perf_counter() - t0,
                )
            if limit is not None and time.perf_counter() - t0 > float(limit):
                break
        seconds = time.perf_counter() - t0
        self.net.eval()
        if val is not None and len(val):
            self.temperature = self._fit_temperature(val, int(c["calibration_sequences"]), rng)
        self.training = {
            "steps": step,
            "planned_steps": total,
            "epochs": round(seen / max(len(train), 1), 4),
            "sequences_seen": seen,
            "train_sequences": len(train),
            "seconds": round(seconds, 2),
            "seconds_per_epoch": round(seconds / max(step, 1) * per_epoch, 1),
            "final_loss": float(np.mean(losses[-50:])) if losses else None,
            "temperature": self.temperature,
            "stopped_by_time_limit": step < total,
            "torch_threads": torch.get_num_threads(),
            "parameters": sum(p.numel() for p in self.net.parameters()),
        }
        return self.training

    def _logits(self, seqs: SequenceSet, batch: int = 512) -> np.ndarray:
        """(num_prefixes, G) raw logits, in prefix-row order."""
        if int(seqs.lengths.max(initial=0)) > int(self.config["max_len"]):
            raise CdpInputError(
                f"a sequence is longer than the model's {self.config['max_len']} positions",
                path="<sequence>",
            )
        out = np.empty((seqs.num_prefixes, len(self.goals)), dtype=np.float32)
        order = np.argsort(seqs.lengths, kind="stable")  # similar lengths pad less
        with torch.inference_mode():
            for lo in range(0, len(order), batch):
                rows = order[lo : lo + batch]
                rows = rows[seqs.lengths[rows] > 0]
                if not len(rows):
                    continue
                tokens = torch.from_numpy(seqs.padded(pad=-1, rows=rows) + 1)
                live = (tokens > 0).numpy()
                z = self.net(tokens).numpy()
                idx = seqs.offsets[rows][:, None] + np.arange(tokens.shape[1])
                out[idx[live]] = z[live]
        return out

    def _fit_temperature(self, val: SequenceSet, n: int, rng: np.random.Generator) -> float:
        rows = np.sort(rng.choice(len(val), size=min(n, len(val)), replace=False))
        sub = val.subset(rows)
        z = self._logits(sub).astype(np.float64)
        truth = sub.prefix_goal()

        def nll(log_t: float) -> float:
            s = z / math.exp(log_t)
            s = s - s.max(axis=1, keepdims=True)
            lse = np.log(np.exp(s).sum(axis=1))
            return float(np.mean(lse - s[np.arange(len(truth)), truth]))

        lo, hi = math.log(0.05), math.log(20.0)  # golden-section search on log T
        g = (math.sqrt(5) - 1) / 2
        a, b = hi - g * (hi - lo), lo + g * (hi - lo)
        fa, fb = nll(a), nll(b)
        for _ in range(40):
            if fa < fb:
                hi, b, fb = b, a, fa
                a = hi - g * (hi - lo)
                fa = nll(a)
            else:
                lo, a, fa = a, b, fb
                b = lo + g * (hi - lo)
                fb = nll(b)
        return round(math.exp((lo + hi) / 2), 6)

    def prefix_proba(self, seqs: SequenceSet) -> np.ndarray:
        self.net.eval()
        z = self._logits(seqs).astype(np.float64) / self.temperature
        z -= z.max(axis=1, keepdims=True) if len(z) else 0.0
        e = np.exp(z)
        return e / e.sum(axis=1, keepdims=True)

    def state(self) -> dict[str, Any]:
        return {"temperature": self.temperature}

    def weights(self) -> dict[str, bytes]:
        buf = io.BytesIO()
        torch.save(self.net.state_dict(), buf)
        return {"weights.pt": buf.getvalue()}

    @classmethod
    def from_files(cls, meta: dict[str, Any], folder: Path, bank: Any) -> TransformerPredictor:
        m = cls(tuple(meta["goals"]), tuple(meta["vocab"]), meta["domain_hash"], meta["config"])
        try:
            state = torch.load(folder / "weights.pt", map_location="cpu", weights_only=True)
            m.net.load_state_dict(state)
        except (RuntimeError, EOFError, pickle.UnpicklingError) as err:
            raise CdpInputError(
                f"cannot load the transformer weights: {err}", path=folder / "weights.pt"
            ) from err
        m.net.eval()
        m.temperature = float(meta.get("state", {}).get("temperature", 1.0))
        m.training = meta.get("training", {})
        return m

    def check_loaded(self) -> None:
        if not (math.isfinite(self.temperature) and self.temperature > 0):
            raise ValueError(f"model.json: temperature {self.temperature} is not a positive number")
        for name, t in self.net.state_dict().items():
            if t.is_floating_point() and not bool(torch.isfinite(t).all()):
                raise ValueError(f"weights.pt: {name} holds non-finite values (NaN or infinity)")
