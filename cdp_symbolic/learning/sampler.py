"""Batches of exactly uniform linearizations of one goal, as a padded int matrix.

Choice-free networks are sampled structurally for a whole batch at once: a chain
concatenates its children; an interleaving clique places its children's steps by a
uniformly permuted row of child labels (every interleaving equally likely); a
non-interleaving clique orders whole blocks by a uniform permutation. Networks with
a ``choice`` fall back to :func:`cdp_symbolic.policies.sampling.sample_sequence`
(exact integer draws), one sequence at a time.
"""

from __future__ import annotations

import numpy as np

from cdp_symbolic.htn.model import NodeKind
from cdp_symbolic.policies.bank import GoalBank
from cdp_symbolic.policies.compiled import CNode
from cdp_symbolic.policies.sampling import sample_sequence


def _batch(n: CNode, rng: np.random.Generator, size: int) -> np.ndarray:
    """(size, len) step bits of ``size`` independent uniform linearizations of ``n``."""
    if n.kind is NodeKind.STEP:
        return np.full((size, 1), n.bit, dtype=np.int32)
    parts = [_batch(c, rng, size) for c in n.children]
    if n.kind is NodeKind.CHAIN or len(parts) == 1:
        return np.concatenate(parts, axis=1)
    lens = np.array([p.shape[1] for p in parts])
    total = int(lens.sum())
    if n.interleave:
        labels = rng.permuted(np.tile(np.repeat(np.arange(len(parts)), lens), (size, 1)), axis=1)
    else:
        order = rng.permuted(np.tile(np.arange(len(parts)), (size, 1)), axis=1)
        labels = np.repeat(order.ravel(), lens[order].ravel()).reshape(size, total)
    out = np.empty((size, total), dtype=np.int32)
    for i, p in enumerate(parts):
        # Boolean-mask assignment fills row by row, left to right: child i's steps
        # land in its label slots in their own order.
        out[labels == i] = p.ravel()
    return out


def sample_batch(goal: GoalBank, rng: np.random.Generator, size: int,
                 pad: int) -> tuple[np.ndarray, np.ndarray]:
    """``size`` uniform linearizations of ``goal``: (steps padded with ``pad``, lengths)."""
    if size <= 0:
        return np.empty((0, 0), dtype=np.int32), np.empty(0, dtype=np.int32)
    if not goal.root.has_choice:
        seqs = _batch(goal.root, rng, size)
        return seqs, np.full(size, seqs.shape[1], dtype=np.int32)
    rows = [sample_sequence(goal, rng) for _ in range(size)]
    lengths = np.array([len(r) for r in rows], dtype=np.int32)
    seqs = np.full((size, int(lengths.max())), pad, dtype=np.int32)
    for i, r in enumerate(rows):
        seqs[i, :len(r)] = r
    return seqs, lengths
