"""Informativeness M(s, H) and Critical Decision Point sets (Eq. 8-9, SPEC §4).

``M = sum_{i<j} D(pi_i(.|D), pi_j(.|D))`` over the goals taking part:
history-conditioned (the paper's method) uses the goals alive under the belief,
optionally weighting each pair by ``b_i b_j``; history-agnostic ("vanilla CDP") uses
every goal, each projected onto its own done steps.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass
from enum import Enum
from typing import TypeVar

import numpy as np

from cdp_symbolic.inference.divergence import DIVERGENCES
from cdp_symbolic.policies.bank import PolicyBank
from cdp_symbolic.reductions import dot
from cdp_symbolic.types import DoneSet

K = TypeVar("K", bound=Hashable)


class History(Enum):
    CONDITIONED = "conditioned"
    AGNOSTIC = "agnostic"


def dist_matrix(
    bank: PolicyBank, done: DoneSet, goals: Sequence[int], human: int | None = None
) -> tuple[np.ndarray, list[int]]:
    """Rows: the goals' next-step distributions over the union of their supports;
    ``human``: the steps of ``done`` that the human did (``Tracker.human_done``; None:
    not known, read as ``GoalBank._key`` says).

    A goal with nothing left to do puts its mass on a virtual "finished" column
    (support entry ``-1``), so every row is a distribution.
    """
    parts = [bank.goals[g].support(done, human) for g in goals]
    full = np.zeros((len(goals), len(bank.vocab) + 1))
    if parts:
        rows = np.repeat(np.arange(len(goals)), [len(b) for b, _ in parts])
        full[rows, np.concatenate([b for b, _ in parts])] = np.concatenate([p for _, p in parts])
        full[[i for i, (b, _) in enumerate(parts) if not len(b)], -1] = 1.0
    cols = np.flatnonzero(full.any(axis=0))
    support = [int(c) if c < len(bank.vocab) else -1 for c in cols]
    return full[:, cols], support


def informativeness(
    mat: np.ndarray, divergence: str = "tv", weights: np.ndarray | None = None
) -> float:
    """Sum over row pairs i<j of D(row_i, row_j), optionally times w_i w_j.

    ``divergence`` is a key of :data:`DIVERGENCES`; a multiple of TV takes the closed form.
    """
    n = mat.shape[0]
    if n < 2:
        return 0.0
    d = DIVERGENCES[divergence]
    if weights is None and d.tv_multiple is not None:
        # sum_{i<j} TV_ij = C(n,2) - sum_k sum_{i<j} min(p_ik, p_jk); with a column
        # sorted ascending, sum_{i<j} min = sum_i v_i (n - 1 - i). Both sums run left
        # to right (columns in support order, then ranks), never through BLAS: the
        # CDP table repeats these operations (precompute._tv_of_block), bit for bit.
        srt = np.sort(mat, axis=0)
        ranks = np.cumsum(srt, axis=1)[:, -1]
        mins = dot(np.arange(n - 1, -1, -1, dtype=float), ranks)
        tv = max(0.0, n * (n - 1) / 2 - mins)
        return tv * d.tv_multiple
    dm = d.matrix(mat)
    if weights is not None:
        dm = dm * np.outer(weights, weights)
    # the matrices are symmetric with a zero diagonal: half the total is the i<j sum
    return float(0.5 * (dm.sum() - np.trace(dm)))


def participants(bank: PolicyBank, belief: np.ndarray | None, mode: History) -> list[int]:
    if mode is History.AGNOSTIC or belief is None:
        return list(range(len(bank)))
    return [i for i in range(len(bank)) if belief[i] > 0]


def score(
    bank: PolicyBank,
    done: DoneSet,
    belief: np.ndarray | None = None,
    divergence: str = "tv",
    mode: History = History.CONDITIONED,
    weighted: bool = False,
    human: int | None = None,
) -> float:
    """M(s, H) at done-set ``done`` with belief ``b(.|H)``; ``human`` as in
    :func:`dist_matrix`."""
    goals = participants(bank, belief, mode)
    mat, _ = dist_matrix(bank, done, goals, human)
    w = belief[goals] if (weighted and belief is not None) else None
    return informativeness(mat, divergence, w)


@dataclass(frozen=True, slots=True)
class Decisive:
    """A step that splits the live goals: which of them would take it, and how likely."""

    step: str
    goals: tuple[str, ...]
    probs: tuple[float, ...]


def decisive_steps(
    bank: PolicyBank,
    done: DoneSet,
    goals: Sequence[int],
    limit: int = 8,
    human: int | None = None,
) -> list[Decisive]:
    """Next steps prescribed by some but not all of ``goals``, most balanced split first;
    ``human`` as in :func:`dist_matrix`."""
    mat, support = dist_matrix(bank, done, goals, human)
    out = []
    n = len(goals)
    for c, bit in enumerate(support):
        if bit < 0:
            continue
        who = [i for i in range(n) if mat[i, c] > 0]
        if 0 < len(who) < n:
            out.append((abs(len(who) - n / 2), bit, c, who))
    out.sort(key=lambda t: (t[0], t[1]))
    return [
        Decisive(
            bank.vocab.steps[bit],
            tuple(bank.names[goals[i]] for i in who),
            tuple(float(mat[i, c]) for i in who),
        )
        for _, bit, c, who in out[:limit]
    ]


def cdp_set(scores: Mapping[K, float], theta: float) -> set[K]:
    """S_CDP = { s : M(s) > theta } (Eq. 9); ``s`` a done-set here, a grid cell in
    hide-and-seek."""
    return {s for s, m in scores.items() if m > theta}
