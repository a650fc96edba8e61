"""Exact Bayes posteriors for every prefix of a batch of solo human sequences (Eq. 4/7).

For the human's sequence ``s_1 .. s_T`` (uniform prior, no robot steps) the belief
after prefix t is ``prod_{k<=t} pi_g(s_k | {s_1..s_{k-1}})`` normalised over goals;
an update where every goal gets 0 keeps the previous belief, as
:func:`cdp_symbolic.inference.belief.update` does.

The likelihoods are computed per goal for a whole batch at once. For chain/clique
networks that interleave, ``pi_g(s | D)`` is 0 unless s is in g, not done, and its
predecessor mask is done; otherwise it is the product over s's clique ancestors of
``remaining(child) / remaining(clique)`` (the table ``GoalBank.fast`` of
:mod:`cdp_symbolic.policies.bank`). Every mask in that formula is a *column*; the
number of done steps in each column at each time is an exclusive cumulative sum of a
table lookup, so one goal costs a few array operations of size (batch, T, columns).
Goals with a ``choice`` or a non-interleaving clique use ``GoalBank.pi`` (memoised).

:meth:`PosteriorEngine.switching_posteriors` is the goal-switching filter of SPEC §11
(:func:`cdp_symbolic.inference.belief.update` with ``hazard``) over the same
likelihoods, unpruned (a goal with likelihood 0 can come back after a switch) and one
step at a time, since the switch prior does not factor into a product.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdp_symbolic.grounding.task import iter_bits
from cdp_symbolic.policies.bank import GoalBank, PolicyBank


@dataclass(frozen=True, slots=True)
class GoalTable:
    """The fast-path formula of one goal as lookup tables over step index (pad = V)."""

    member: np.ndarray  # (V+1,) bool: the step belongs to g
    hits: np.ndarray  # (V+1, C) int8 or int32: the step lies in column c
    size: np.ndarray  # (C,) column sizes
    pred: np.ndarray  # (V+1,) the column of the step's predecessor mask
    num: np.ndarray  # (V+1, K) child columns, padded with the constant-1 column
    den: np.ndarray  # (V+1, K) clique columns, padded likewise


def goal_table(goal: GoalBank, vocab_size: int) -> GoalTable | None:
    """The lookup tables of ``goal``, or None when it needs the slow path."""
    fast = goal.fast
    if fast is None:
        return None
    # column 0: the empty mask (size 0, so "all done"); column 1: constant 1.
    columns: dict[int, int] = {0: 0}

    def col(mask: int) -> int:
        return columns.setdefault(mask, len(columns) + 1)

    depth = max((len(r) for _, r in fast.values()), default=0)
    v1 = vocab_size + 1
    member = np.zeros(v1, dtype=bool)
    pred = np.zeros(v1, dtype=np.intp)
    num = np.ones((v1, max(depth, 1)), dtype=np.intp)
    den = np.ones((v1, max(depth, 1)), dtype=np.intp)
    for bit, (pmask, ratio) in fast.items():
        member[bit] = True
        pred[bit] = col(pmask)
        for k, (child, clique) in enumerate(ratio):
            num[bit, k], den[bit, k] = col(child), col(clique)
    n_cols = len(columns) + 1
    # counts stay below the largest column size: int8 when it fits (faster cumsum)
    small = max((m.bit_count() for m in columns), default=1) < 127
    dtype = np.int8 if small else np.int32
    hits = np.zeros((v1, n_cols), dtype=dtype)
    size = np.zeros(n_cols, dtype=dtype)
    size[1] = 1
    for mask, c in columns.items():
        if c == 0:
            continue
        bits = list(iter_bits(mask))
        hits[bits, c] = 1
        size[c] = len(bits)
    return GoalTable(member, hits, size, pred, num, den)


def _fast_likelihood(t: GoalTable, seqs: np.ndarray, fresh: np.ndarray) -> np.ndarray:
    """(T, B) pi_g(s_t | s_<t) on the fast path (padding gives 0; the caller masks it)."""
    st = np.ascontiguousarray(seqs.T)  # time-major: cumsum adds whole rows
    h = t.hits[st]  # (T, B, C)
    rem = np.empty_like(h)
    if len(h):
        rem[0] = t.size
    for k in range(1, len(h)):  # an explicit loop: numpy's cumsum over axis 0 is slow
        np.subtract(rem[k - 1], h[k - 1], out=rem[k])
    pred_rem = np.take_along_axis(rem, t.pred[st][..., None], axis=2)[..., 0]
    num = np.take_along_axis(rem, t.num[st], axis=2)
    den = np.take_along_axis(rem, t.den[st], axis=2)
    ok = t.member[st] & fresh.T & (pred_rem == 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.prod(num / den, axis=2)
    return np.where(ok, ratio, 0.0)


def _slow_likelihood(
    goal: GoalBank, seqs: np.ndarray, lengths: np.ndarray, memo: dict[tuple[int, int], float]
) -> np.ndarray:
    out = np.zeros(seqs.shape[::-1], dtype=float)
    for i, row in enumerate(seqs.tolist()):
        done = 0
        for k in range(int(lengths[i])):
            bit = row[k]
            key = (bit, done & goal.mask)
            p = memo.get(key)
            if p is None:
                # a human-only history: the human did all of D (SPEC §2)
                p = memo[key] = goal.pi(bit, done, done) if not (done >> bit) & 1 else 0.0
            out[k, i] = p
            done |= 1 << bit
    return out


def _fresh(seqs: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """(B, T) True where s_t was not already done earlier in its sequence."""
    b, t = seqs.shape
    order = np.argsort(seqs, axis=1, kind="stable")
    srt = np.take_along_axis(seqs, order, axis=1)
    dup_sorted = np.zeros((b, t), dtype=bool)
    dup_sorted[:, 1:] = srt[:, 1:] == srt[:, :-1]
    fresh = np.empty((b, t), dtype=bool)
    np.put_along_axis(fresh, order, ~dup_sorted, axis=1)
    return fresh & (np.arange(t) < lengths[:, None])


class PosteriorEngine:
    """Vectorised exact likelihoods and posteriors over one policy bank."""

    def __init__(self, bank: PolicyBank) -> None:
        self.bank = bank
        self.pad = len(bank.vocab)
        self.tables = [goal_table(g, self.pad) for g in bank.goals]
        self._memo: list[dict[tuple[int, int], float]] = [{} for _ in bank.goals]

    def likelihoods(self, seqs: np.ndarray, lengths: np.ndarray, prune: bool = False) -> np.ndarray:
        """(G, T, B) pi_g(s_t | s_<t), goal- and time-major; 1 at padding.

        ``prune`` computes each goal for each sequence only up to its first step outside
        g (likelihood 0), leaving 0 after it: exact for the posterior as long as no
        update is inconsistent (every goal 0), which :meth:`posteriors` checks,
        recomputing such rows unpruned.
        """
        seqs = np.asarray(seqs, dtype=np.intp)
        lengths = np.asarray(lengths, dtype=np.intp)
        b, t = seqs.shape
        valid = np.arange(t) < lengths[:, None]
        seqs = np.where(valid, seqs, self.pad)
        fresh = _fresh(seqs, lengths)
        out = np.zeros((len(self.tables), t, b), dtype=float)
        for gi, (goal, table) in enumerate(zip(self.bank.goals, self.tables, strict=True)):
            for rows, upto in self._groups(goal, table, seqs, valid, prune):
                sub = seqs[rows, :upto]
                if table is not None:
                    lik = _fast_likelihood(table, sub, fresh[rows, :upto])
                else:
                    lik = _slow_likelihood(
                        goal, sub, np.minimum(lengths[rows], upto), self._memo[gi]
                    )
                out[gi][:upto, rows] = lik
        out[:, ~valid.T] = 1.0
        return out

    def _groups(
        self,
        goal: GoalBank,
        table: GoalTable | None,
        seqs: np.ndarray,
        valid: np.ndarray,
        prune: bool,
    ) -> list[tuple[np.ndarray | slice, int]]:
        """Rows grouped by how far in time to compute them (unpruned: all rows, all steps)."""
        b, t = seqs.shape
        if not prune or not t:
            return [(slice(None), t)] if t else []
        member = table.member if table is not None else _member(goal, self.pad)
        outside = ~member[seqs] & valid
        # the first step outside g has likelihood 0; nothing after it matters
        upto = np.where(outside.any(axis=1), outside.argmax(axis=1) + 1, t)
        upto[upto == 1] = 0  # the first step is outside g: nothing to compute
        return [(np.flatnonzero(upto == e), int(e)) for e in np.unique(upto[upto > 0])]

    def posteriors(self, seqs: np.ndarray, lengths: np.ndarray, prune: bool = True) -> np.ndarray:
        """(B, T, G) the exact belief after each prefix (rows past a length repeat the last)."""
        seqs = np.asarray(seqs)
        lengths = np.asarray(lengths)
        post, bad = _filter(self.likelihoods(seqs, lengths, prune))
        if prune and bad.any():
            rows = np.flatnonzero(bad)
            post[rows] = _filter(self.likelihoods(seqs[rows], lengths[rows], False))[0]
        return post

    def switching_posteriors(
        self, seqs: np.ndarray, lengths: np.ndarray, hazard: float
    ) -> np.ndarray:
        """(B, T, G) the switching filter's belief after each prefix (hazard h, SPEC §11).

        Before each step ``b⁻ = (1 - h) b + h (sum(b) - b) / (G - 1)``, then
        ``b ∝ b⁻ pi_g(s | D)``; an update where every goal gets 0 keeps ``b⁻``, as
        :func:`~cdp_symbolic.inference.belief.update` does. Rows past a length repeat
        the last belief.
        """
        seqs = np.asarray(seqs)
        lengths = np.asarray(lengths)
        lik = self.likelihoods(seqs, lengths, prune=False)  # (G, T, B)
        g, t, b = lik.shape
        post = np.empty((b, t, g))
        belief = np.full((b, g), 1.0 / g) if g else np.empty((b, 0))
        valid = np.arange(t) < lengths[:, None]  # (B, T)
        for k in range(t):
            prior = (
                belief
                if g < 2
                else (1.0 - hazard) * belief
                + hazard * ((belief.sum(axis=1, keepdims=True) - belief) / (g - 1))
            )
            cand = prior * lik[:, k].T
            z = cand.sum(axis=1)
            ok = z > 0.0
            new = np.where(ok[:, None], cand / np.where(ok, z, 1.0)[:, None], prior)
            belief = np.where(valid[:, k, None], new, belief)
            post[:, k] = belief
        return post


def _member(goal: GoalBank, pad: int) -> np.ndarray:
    m = np.zeros(pad + 1, dtype=bool)
    m[list(goal.bits)] = True
    return m


def _filter(lik: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Bayes filter over time for a (G, T, B) batch -> (B, T, G) posteriors, and
    which rows had an inconsistent step.

    Products of likelihoods, normalised per prefix; rows where a product vanishes for
    every goal (an inconsistent step, or underflow) are redone step by step.
    """
    g, t, b = lik.shape
    prod = np.empty_like(lik)
    if t:
        prod[:, 0] = lik[:, 0]
    with np.errstate(under="ignore"):
        for k in range(1, t):
            np.multiply(prod[:, k - 1], lik[:, k], out=prod[:, k])
    z = prod.sum(axis=0)  # (T, B)
    redo = (z < 1e-250).any(axis=0) if t else np.zeros(b, dtype=bool)
    z[:, redo] = 1.0
    post = np.ascontiguousarray((prod / z).transpose(2, 1, 0))
    bad = np.zeros(b, dtype=bool)
    rows = np.flatnonzero(redo)
    if rows.size:
        post[rows], bad[rows] = _filter_stepwise(lik[:, :, rows].transpose(2, 1, 0))
    return post, bad


def _filter_stepwise(lik: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    b, t, g = lik.shape
    post = np.empty_like(lik)
    belief = np.full((b, g), 1.0 / g) if g else np.empty((b, 0))
    bad = np.zeros(b, dtype=bool)
    for k in range(t):
        cand = belief * lik[:, k]
        z = cand.sum(axis=1)
        ok = z > 0.0
        bad |= ~ok
        belief = np.where(ok[:, None], cand / np.where(ok, z, 1.0)[:, None], belief)
        post[:, k] = belief
    return post, bad
