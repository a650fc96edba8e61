"""Goal-prediction metrics over prefixes, as pure functions of probability arrays.

Tie convention (the same as ``evaluation.metrics``, the ``cdp eval`` figures): when
the true goal ties with others at the k-th place, a guess scores its share, the
chance that a uniformly random tie-break keeps it in the top k. The exact posterior
often ties goals early in a sequence (Chair and Bench for their first steps): counting
a tie as wrong would let a learned predictor that breaks ties arbitrarily beat its
exact ceiling, and first-index tie-breaking would make the ceiling depend on goal
order. ECE uses the same credit as its "correct" and bins confidences with a 1e-6
snap to the upper bin edge, so an exact posterior (1/5, 1/3, ... sit on the edges
of 15 bins) and its 8-digit stored copy fall in the same bin.

A row that is not a distribution (a NaN, an infinity, a negative entry: a broken
model) is never correct: its top-k credit is 0, its NLL is -log(EPS), it counts as
confidence 1 for ECE, and ``invalid_predictions`` reports how many there were.
"""

from __future__ import annotations

from typing import Any

import numpy as np

EPS = 1e-12
TIE = 1e-9  # relative: probabilities this close to the true goal's count as a tie
EDGE = 1e-6  # a confidence this close below a bin edge (x bins) belongs to the upper bin


def valid_rows(proba: np.ndarray) -> np.ndarray:
    """(N,) whether each row is finite and non-negative (a possible distribution)."""
    with np.errstate(invalid="ignore"):
        return np.isfinite(proba).all(axis=1) & (proba >= 0).all(axis=1)


def _clean(proba: np.ndarray) -> np.ndarray:
    """``proba`` with invalid rows set to 0 (each is scored as wrong by its caller)."""
    return np.where(valid_rows(proba)[:, None], proba, 0.0)


def topk_credit(proba: np.ndarray, truth: np.ndarray, k: int) -> np.ndarray:
    """(N,) the probability that ``truth`` is in the top ``k`` under random tie-breaking
    (0 for an invalid row)."""
    ok = valid_rows(proba)
    proba = _clean(proba)
    p_true = proba[np.arange(len(truth)), truth][:, None]
    tol = TIE * np.maximum(p_true, EPS)
    higher = (proba > p_true + tol).sum(axis=1)
    ties = (np.abs(proba - p_true) <= tol).sum(axis=1)  # includes the true goal: >= 1
    return np.where(ok, np.clip((k - higher) / np.maximum(ties, 1), 0.0, 1.0), 0.0)


def nll(proba: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """(N,) -log of the true goal's probability, clipped at EPS (an invalid row: EPS)."""
    return -np.log(np.maximum(_clean(proba)[np.arange(len(truth)), truth], EPS))


def kl(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(N,) KL(p || q) in nats, 0 log 0 = 0, q clipped at EPS (an invalid q row: EPS)."""
    q = _clean(q)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(p > 0, p * (np.log(np.maximum(p, EPS)) - np.log(np.maximum(q, EPS))), 0.0)
    return terms.sum(axis=1)


def ece(proba: np.ndarray, truth: np.ndarray, bins: int = 15) -> float:
    """Expected calibration error of the top-1 confidence (equal-width bins; a tie for
    the top counts as the chance of a random tie-break picking the true goal)."""
    if not len(truth):
        return 0.0
    conf = np.where(valid_rows(proba), _clean(proba).max(axis=1), 1.0)
    correct = topk_credit(proba, truth, 1)
    which = np.clip(np.floor(conf * bins + EDGE).astype(int), 0, bins - 1)
    total = 0.0
    for b in range(bins):
        m = which == b
        if m.any():
            total += m.sum() * abs(correct[m].mean() - conf[m].mean())
    return float(total / len(truth))


def evaluate(
    proba: np.ndarray, truth: np.ndarray, bayes: np.ndarray, length: np.ndarray
) -> dict[str, Any]:
    """Every figure of ``cdp eval-predictor`` for one predictor on a set of prefixes.

    ``proba`` and ``bayes`` are (N, G): the predictor's and the exact belief after each
    prefix; ``truth`` (N,) the sampled goal; ``length`` (N,) the prefix length.
    """
    top1, top3 = topk_credit(proba, truth, 1), topk_credit(proba, truth, 3)
    b1, b3 = topk_credit(bayes, truth, 1), topk_credit(bayes, truth, 3)
    lengths = np.unique(length)
    by_len = []
    for k in lengths.tolist():
        m = length == k
        by_len.append(
            {
                "prefix_length": int(k),
                "prefixes": int(m.sum()),
                "accuracy_top1": float(top1[m].mean()),
                "bayes_accuracy_top1": float(b1[m].mean()),
                "accuracy_top3": float(top3[m].mean()),
                "bayes_accuracy_top3": float(b3[m].mean()),
            }
        )
    return {
        "prefixes": int(len(truth)),
        "accuracy_top1": _mean(top1),
        "accuracy_top3": _mean(top3),
        "nll": _mean(nll(proba, truth)),
        "ece": ece(proba, truth),
        "bayes_accuracy_top1": _mean(b1),
        "bayes_accuracy_top3": _mean(b3),
        "bayes_nll": _mean(nll(bayes, truth)),
        "bayes_ece": ece(bayes, truth),
        "kl_to_bayes": _mean(kl(bayes, proba)),
        "agreement_with_bayes_top1": _mean(
            valid_rows(proba) & (_clean(proba).argmax(axis=1) == bayes.argmax(axis=1))
        ),
        "invalid_predictions": int((~valid_rows(proba)).sum()),
        "by_prefix_length": by_len,
    }


def _mean(x: np.ndarray) -> float:
    return float(np.mean(x)) if len(x) else 0.0
