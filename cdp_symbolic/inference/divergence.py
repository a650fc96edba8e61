"""Symmetric divergences between next-step distributions, as a registry of records (SPEC §4).

Each :class:`Divergence` carries its ``matrix`` function, which takes a stack of aligned
probability vectors (an ``(n, k)`` array, one row a distribution over the same support)
and returns the ``(n, n)`` symmetric matrix of pairwise divergences with a zero
diagonal, together with the properties the rest of the code needs: ``pair_max`` (the
most one pair can contribute, which scales the default threshold), ``count_form`` (the
paper's 0/1 count divergence or its set form, where theta >= 4 applies) and
``tv_multiple`` (when the divergence is a fixed multiple of total variation, so ``M``
has a closed form over sorted columns). Callers name a divergence by its key in
:data:`DIVERGENCES` and read these fields, never the name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: The paper's threshold for the count divergence (theta >= 4).
COUNT_THETA = 4.0


def _pairs(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return p[:, None, :], p[None, :, :]


def tv_matrix(p: np.ndarray) -> np.ndarray:
    """Total variation: half the L1 distance, in [0, 1]."""
    a, b = _pairs(p)
    return 0.5 * np.abs(a - b).sum(-1)


def l1_matrix(p: np.ndarray) -> np.ndarray:
    """L1 distance, in [0, 2]."""
    a, b = _pairs(p)
    return np.abs(a - b).sum(-1)


def js_matrix(p: np.ndarray) -> np.ndarray:
    """Jensen-Shannon divergence in bits, in [0, 1] (0 log 0 = 0)."""
    a, b = _pairs(p)
    m = 0.5 * (a + b)
    with np.errstate(divide="ignore", invalid="ignore"):
        ta = np.where(a > 0, a * np.log2(np.where(a > 0, a, 1) / np.where(m > 0, m, 1)), 0.0)
        tb = np.where(b > 0, b * np.log2(np.where(b > 0, b, 1) / np.where(m > 0, m, 1)), 0.0)
    return np.clip(0.5 * (ta.sum(-1) + tb.sum(-1)), 0.0, 1.0)


def hellinger_matrix(p: np.ndarray) -> np.ndarray:
    """Hellinger distance ||sqrt p - sqrt q||_2 / sqrt 2 (= sqrt(1 - sum sqrt(p q))), in [0, 1]."""
    r = np.sqrt(p)
    a, b = _pairs(r)
    return np.clip(np.sqrt(0.5 * ((a - b) ** 2).sum(-1)), 0.0, 1.0)


def count_matrix(p: np.ndarray) -> np.ndarray:
    """The paper's count form: 1 when two goals prescribe different steps (supports differ)."""
    s = p > 0
    a, b = s[:, None, :], s[None, :, :]
    return (a != b).any(-1).astype(float)


def disjoint_matrix(p: np.ndarray) -> np.ndarray:
    """The count form for set-valued policies: 1 when two goals share no step at all.

    A policy with tied best steps (a grid route with several shortest moves) prescribes
    a set; two such policies disagree for sure only when their sets are disjoint. For
    deterministic policies this equals ``count``.
    """
    s = (p > 0).astype(np.int64)  # integer products: exact, and no BLAS
    return (s @ s.T == 0).astype(float)


@dataclass(frozen=True, slots=True)
class Divergence:
    """One registered divergence: its pairwise matrix and the properties callers read.

    ``tv_multiple`` is ``c`` when ``D = c * TV`` exactly (``None`` otherwise).
    """

    name: str
    matrix: Callable[[np.ndarray], np.ndarray]
    pair_max: float
    count_form: bool = False
    tv_multiple: float | None = None


DIVERGENCES: dict[str, Divergence] = {
    d.name: d
    for d in (
        Divergence("tv", tv_matrix, 1.0, tv_multiple=1.0),
        Divergence("l1", l1_matrix, 2.0, tv_multiple=2.0),
        Divergence("js", js_matrix, 1.0),
        Divergence("hellinger", hellinger_matrix, 1.0),
        Divergence("count", count_matrix, 1.0, count_form=True),
        Divergence("disjoint", disjoint_matrix, 1.0, count_form=True),
    )
}


def divergence(name: str, p: np.ndarray, q: np.ndarray) -> float:
    """D(p, q) for one pair of aligned distributions."""
    return float(DIVERGENCES[name].matrix(np.stack([p, q]))[0, 1])


def default_theta(name: str, n_goals: int) -> float:
    """A documented default CDP threshold: half the largest possible M for ``n_goals``.

    For a count form (``count``, and its set form ``disjoint``) the paper's theta = 4 is
    used instead.
    """
    d = DIVERGENCES[name]
    if d.count_form:
        return COUNT_THETA
    return 0.5 * d.pair_max * n_goals * (n_goals - 1) / 2
