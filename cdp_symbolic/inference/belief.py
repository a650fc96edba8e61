"""Exact Bayes filter over goals for turn-based joint histories (Eq. 4/7, SPEC §3).

Human steps are evidence: ``b(g) <- pi_g(s | D) b(g) / Z``. Robot steps only change
the done-set. With ``epsilon`` noise the likelihood is
``(1 - eps) pi_g(s | D) + eps / n`` with ``n`` the human's applicable steps. If every
goal gets likelihood 0 the belief is kept as it was and the update is flagged.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Protocol

import numpy as np

from cdp_symbolic.policies.bank import PolicyBank


class GoalModels(Protocol):
    """What the filter needs of a bank: how many goals, and pi_g(s | D) for all of them.

    :class:`~cdp_symbolic.policies.bank.PolicyBank` is one; hide-and-seek's strategy
    bank is another (its "done-set" is the hider's cell).
    """

    def __len__(self) -> int: ...

    def likelihood(self, bit: int, done: int) -> np.ndarray: ...


@dataclass(frozen=True, slots=True)
class Update:
    """The outcome of one human step: new belief, likelihoods, and whether all were 0."""

    belief: np.ndarray
    likelihood: np.ndarray
    inconsistent: bool


def uniform(bank: GoalModels) -> np.ndarray:
    """The uniform prior over goals."""
    return np.full(len(bank), 1.0 / len(bank))


def likelihoods(bank: GoalModels, bit: int, done: int, epsilon: float = 0.0,
                n_applicable: int = 0) -> np.ndarray:
    """pi_g(s | D) for every goal (with the optional epsilon mixture)."""
    lik = bank.likelihood(bit, done)
    if epsilon > 0.0:
        lik = (1.0 - epsilon) * lik + (epsilon / n_applicable if n_applicable else 0.0)
    return lik


def update(bank: GoalModels, belief: np.ndarray, bit: int, done: int,
           epsilon: float = 0.0, n_applicable: int = 0) -> Update:
    """One Bayes step after the human does step ``bit`` at done-set ``done``."""
    lik = likelihoods(bank, bit, done, epsilon, n_applicable)
    post = lik * belief
    z = post.sum()
    if not z > 0.0:
        return Update(belief.copy(), lik, True)
    return Update(post / z, lik, False)


def update_exact(bank: PolicyBank, belief: list[Fraction], bit: int,
                 done: int) -> tuple[list[Fraction], bool]:
    """The same update in rational arithmetic (noise-free)."""
    lik = [g.pi_exact(bit, done) for g in bank.goals]
    post = [p * b for p, b in zip(lik, belief, strict=True)]
    z = sum(post)
    if z == 0:
        return list(belief), True
    return [p / z for p in post], False


def top_k(bank: PolicyBank, belief: np.ndarray, k: int = 3) -> list[tuple[str, float]]:
    """The k most likely goals, ties broken by goal order."""
    order = sorted(range(len(bank)), key=lambda i: (-belief[i], i))[:k]
    return [(bank.names[i], float(belief[i])) for i in order]
