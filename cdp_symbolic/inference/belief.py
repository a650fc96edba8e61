"""Exact Bayes filter over goals for turn-based joint histories (Eq. 4/7, SPEC §3, §11).

Human steps are evidence: ``b(g) <- pi_g(s | D) b⁻(g) / Z``. Robot steps only change
the done-set (no evidence, no switch prior); ``human``, the steps of D that the human
did, tells pi which blocks the human has started (SPEC §2). With ``epsilon`` noise the
likelihood is ``(1 - eps) pi_g(s | D) + eps / n`` with ``n`` the human's applicable
steps, except for a goal that is complete at D: it explains no further human step
(likelihood 0, noise or not), so the belief drops it at the next human step.

``b⁻`` is the goal-switching prior of SPEC §11 with hazard ``h`` (a human who may
change their mind before each of their steps):
``b⁻(g) = (1 - h) b(g) + h sum_{g' != g} b(g') / (|G| - 1)``. With ``h = 0`` it is
``b`` itself, bit for bit (``1.0 * b + 0.0 * x == b``), so the filter is §3's. If
every goal gets ``b⁻(g) pi_g(s | D) = 0`` the update is flagged and the belief is
``b⁻``: the step is treated as carrying no evidence. For ``0 < h < 1`` and two or
more goals every ``b⁻(g) > 0``, so only a step that no goal can take next does that.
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


def _likelihood(bank: GoalModels, bit: int, done: int, human: int | None) -> np.ndarray:
    """``bank.likelihood``, told who did the steps when ``human`` is given (a
    :class:`PolicyBank`; other banks have no blocks and never get it)."""
    if human is None:
        return bank.likelihood(bit, done)
    return bank.likelihood(bit, done, human)  # type: ignore[call-arg]


@dataclass(frozen=True, slots=True)
class Update:
    """The outcome of one human step: new belief, likelihoods, and whether all were 0."""

    belief: np.ndarray
    likelihood: np.ndarray
    inconsistent: bool


def uniform(bank: GoalModels) -> np.ndarray:
    """The uniform prior over goals."""
    return np.full(len(bank), 1.0 / len(bank))


def likelihoods(
    bank: GoalModels,
    bit: int,
    done: int,
    epsilon: float = 0.0,
    n_applicable: int = 0,
    human: int | None = None,
) -> np.ndarray:
    """pi_g(s | D) for every goal (with the optional epsilon mixture; a goal complete
    at D keeps likelihood 0). ``human``: the steps of ``done`` the human did (None:
    all of them)."""
    lik = _likelihood(bank, bit, done, human)
    if epsilon > 0.0:
        lik = (1.0 - epsilon) * lik + (epsilon / n_applicable if n_applicable else 0.0)
        finished = getattr(bank, "finished", None)  # PolicyBank's; strategy banks have none
        if finished is not None:
            lik[finished(done)] = 0.0
    return lik


def switch_prior(belief: np.ndarray, hazard: float) -> np.ndarray:
    """b⁻ = (1 - h) b + h (sum(b) - b) / (|G| - 1) (SPEC §11); ``belief`` itself for |G| = 1."""
    n = len(belief)
    if n < 2:
        return belief
    return (1.0 - hazard) * belief + hazard * ((belief.sum() - belief) / (n - 1))


def switch_prior_exact(belief: list[Fraction], hazard: Fraction) -> list[Fraction]:
    """:func:`switch_prior` in rational arithmetic."""
    n = len(belief)
    if n < 2:
        return list(belief)
    total = sum(belief, Fraction(0))
    return [(1 - hazard) * b + hazard * (total - b) / (n - 1) for b in belief]


def bayes(prior: np.ndarray, lik: np.ndarray) -> np.ndarray | None:
    """The Bayes step ``lik * prior / Z``; None when ``Z`` is not positive (no goal could
    have taken the step). The one copy of it: the filter and the planner's tree use it."""
    post = lik * prior
    z = post.sum()
    if not z > 0.0:
        return None
    return post / z


def update(
    bank: GoalModels,
    belief: np.ndarray,
    bit: int,
    done: int,
    epsilon: float = 0.0,
    n_applicable: int = 0,
    *,
    hazard: float = 0.0,
    human: int | None = None,
) -> Update:
    """One Bayes step after the human does step ``bit`` at done-set ``done``.

    ``hazard``: the probability that the human switched goal just before this step;
    ``human``: the steps of ``done`` that the human did (None: not known, read as
    ``GoalBank._key`` says).
    """
    lik = likelihoods(bank, bit, done, epsilon, n_applicable, human)
    prior = switch_prior(belief, hazard)
    post = bayes(prior, lik)
    if post is None:
        return Update(np.array(prior, copy=True), lik, True)
    return Update(post, lik, False)


def update_exact(
    bank: PolicyBank,
    belief: list[Fraction],
    bit: int,
    done: int,
    *,
    hazard: Fraction = Fraction(0),
    human: int | None = None,
) -> tuple[list[Fraction], bool]:
    """The same update in rational arithmetic (noise-free); ``hazard`` and ``human`` as
    in :func:`update`."""
    lik = [g.pi_exact(bit, done, human) for g in bank.goals]
    prior = switch_prior_exact(belief, Fraction(hazard))
    post = [p * b for p, b in zip(lik, prior, strict=True)]
    z = sum(post)
    if z == 0:
        return prior, True
    return [p / z for p in post], False


def top_k(bank: PolicyBank, belief: np.ndarray, k: int = 3) -> list[tuple[str, float]]:
    """The k most likely goals, ties broken by goal order."""
    order = sorted(range(len(bank)), key=lambda i: (-belief[i], i))[:k]
    return [(bank.names[i], float(belief[i])) for i in order]
