"""Step sequences with their goals and per-prefix soft labels, as flat arrays.

A :class:`SequenceSet` holds ``n`` sequences over a step vocabulary: the step indices
of all sequences one after another (``tokens``), where each starts (``offsets``),
the true goal of each (``goal``) and optionally the exact Bayes posterior after each
prefix (``posteriors``, one row per step). Prefix ``k`` of a sequence (``k >= 1``)
is its first ``k`` steps; row ``offsets[i] + k - 1`` is its label.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cdp_symbolic.errors import CdpInputError


@dataclass(frozen=True)
class SequenceSet:
    """Sequences (flat step indices), their goals and optional per-prefix posteriors."""

    goals: tuple[str, ...]
    vocab: tuple[str, ...]
    tokens: np.ndarray  # (total,) int32 step indices
    offsets: np.ndarray  # (n + 1,) int64
    goal: np.ndarray  # (n,) int32 goal indices
    posteriors: np.ndarray | None = None  # (total, G) exact belief after each prefix

    def __len__(self) -> int:
        return len(self.goal)

    @property
    def lengths(self) -> np.ndarray:
        return np.diff(self.offsets)

    @property
    def num_prefixes(self) -> int:
        return int(self.offsets[-1])

    def padded(self, pad: int | None = None, rows: np.ndarray | None = None) -> np.ndarray:
        """(n, max length) step indices, padded with ``pad`` (default: len(vocab))."""
        pad = len(self.vocab) if pad is None else pad
        rows = np.arange(len(self)) if rows is None else np.asarray(rows)
        lens = self.lengths[rows]
        width = int(lens.max()) if len(rows) else 0
        out = np.full((len(rows), width), pad, dtype=np.int64)
        mask = np.arange(width) < lens[:, None]
        idx = self.offsets[rows][:, None] + np.arange(width)
        out[mask] = self.tokens[idx[mask]]
        return out

    def prefix_goal(self) -> np.ndarray:
        """(total,) the true goal of each prefix row."""
        return np.repeat(self.goal, self.lengths)

    def prefix_length(self) -> np.ndarray:
        """(total,) k of each prefix row (1-based)."""
        return np.arange(self.num_prefixes) - np.repeat(self.offsets[:-1], self.lengths) + 1

    def steps(self, i: int) -> list[str]:
        return [self.vocab[t] for t in self.tokens[self.offsets[i] : self.offsets[i + 1]]]

    def subset(self, rows: np.ndarray) -> SequenceSet:
        """The sequences ``rows`` (in that order)."""
        rows = np.asarray(rows, dtype=np.int64)
        lens = self.lengths[rows]
        offsets = np.concatenate([[0], np.cumsum(lens)]).astype(np.int64)
        idx = np.repeat(self.offsets[rows] - offsets[:-1], lens) + np.arange(offsets[-1])
        post = self.posteriors[idx] if self.posteriors is not None else None
        return SequenceSet(self.goals, self.vocab, self.tokens[idx], offsets, self.goal[rows], post)


def encode(
    sequences: Sequence[Sequence[str]], vocab: tuple[str, ...], goals: tuple[str, ...] = ()
) -> SequenceSet:
    """Step-name sequences -> a SequenceSet (goal -1); unknown steps are an input error."""
    index = {s: i for i, s in enumerate(vocab)}
    lens = [len(s) for s in sequences]
    tokens = np.empty(sum(lens), dtype=np.int32)
    k = 0
    for seq in sequences:
        for step in seq:
            got = index.get(str(step))
            if got is None:
                from cdp_symbolic.errors import suggest

                raise CdpInputError(
                    f"unknown step {step!r}", path="<sequence>", hint=suggest(str(step), vocab)
                )
            tokens[k] = got
            k += 1
    offsets = np.concatenate([[0], np.cumsum(lens)]).astype(np.int64)
    return SequenceSet(goals, vocab, tokens, offsets, np.full(len(lens), -1, dtype=np.int32))


def last_rows(seqs: SequenceSet) -> np.ndarray:
    """The prefix row of each whole sequence (-1 for empty sequences)."""
    return seqs.offsets[1:] - 1
