"""Symmetric divergences between next-step distributions, as a registry (SPEC §4).

Every function takes two aligned probability vectors (numpy arrays over the same
support) and returns a finite float. ``pairwise`` computes the full matrix for a
stack of distributions at once.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Divergence = Callable[[np.ndarray, np.ndarray], float]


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
    s = (p > 0).astype(float)
    return (s @ s.T == 0).astype(float)


DIVERGENCES: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "tv": tv_matrix,
    "l1": l1_matrix,
    "js": js_matrix,
    "hellinger": hellinger_matrix,
    "count": count_matrix,
    "disjoint": disjoint_matrix,
}

# Largest value one pair can contribute, to scale default thresholds.
PAIR_MAX: dict[str, float] = {"tv": 1.0, "l1": 2.0, "js": 1.0, "hellinger": 1.0, "count": 1.0,
                             "disjoint": 1.0}


def divergence(name: str, p: np.ndarray, q: np.ndarray) -> float:
    """D(p, q) for one pair of aligned distributions."""
    return float(DIVERGENCES[name](np.stack([p, q]))[0, 1])


def default_theta(name: str, n_goals: int) -> float:
    """A documented default CDP threshold: half the largest possible M for ``n_goals``.

    For ``count`` (and its set form ``disjoint``) the paper's theta = 4 is used instead.
    """
    if name in ("count", "disjoint"):
        return 4.0
    return 0.5 * PAIR_MAX[name] * n_goals * (n_goals - 1) / 2
