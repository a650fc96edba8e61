"""The seeker's belief over hider strategies (Eq. 4/7 with the Alg. 3 marginal).

``b(g) <- pi_g(observed move | cell) b(g) / Z`` on turns where the seeker saw the hider
both before and after its move. Moves the seeker knows to be evasive (it was in the
hider's view when the hider moved, or within ``Evasion.steps`` turns after that) are
the same under every strategy and are skipped. ``epsilon`` mixes a uniform choice over
the legal moves into each ``pi_g`` (a hider off its model, e.g. evading unseen); with
``epsilon = 0`` every strategy can get likelihood 0, and then the previous belief is
kept and ``stuck`` is set: never NaN.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from cdp_symbolic.scenarios.hide_seek.game import Observation, Scenario
from cdp_symbolic.scenarios.hide_seek.grid import Cell
from cdp_symbolic.scenarios.hide_seek.strategies import HiderPolicy
from cdp_symbolic.scenarios.hide_seek.world import World

DEFAULT_EPSILON = 0.05


@dataclass(frozen=True, slots=True)
class Belief:
    """A distribution over the bank's strategies, in bank order."""

    probs: tuple[float, ...]
    stuck: bool = False

    @classmethod
    def uniform(cls, n: int) -> Belief:
        return cls(tuple(1.0 / n for _ in range(n)))

    def top(self) -> int:
        """Index of the most likely strategy (the first on ties)."""
        return max(range(len(self.probs)), key=lambda i: (self.probs[i], -i))

    def live(self, prune: float = 0.0) -> list[int]:
        """Strategies with ``b > 0`` and ``b >= prune * max b``."""
        best = max(self.probs)
        return [i for i, b in enumerate(self.probs) if b > 0 and b >= prune * best]


def bayes_update(belief: Belief, likelihoods: Sequence[float]) -> Belief:
    """Posterior from per-strategy likelihoods; all-zero keeps the prior, flagged."""
    post = [b * (x if x > 0 else 0.0) for b, x in zip(belief.probs, likelihoods, strict=True)]
    total = math.fsum(post)
    if not total > 0 or not math.isfinite(total):
        return Belief(belief.probs, stuck=True)
    return Belief(tuple(p / total for p in post))


def move_likelihoods(
    policies: Sequence[HiderPolicy], world: World, src: Cell, dst: Cell, epsilon: float
) -> list[float]:
    """``(1 - eps) pi_g(dst | src) + eps / |legal moves|`` for every strategy g."""
    legal = world.moves(src)
    floor = epsilon / len(legal) if dst in legal else 0.0
    return [(1.0 - epsilon) * p.probability(src, dst) + floor for p in policies]


@dataclass(slots=True)
class SightingFilter:
    """Feeds consecutive sightings into ``bayes_update`` (mutable: one per episode)."""

    scenario: Scenario
    epsilon: float = DEFAULT_EPSILON
    belief: Belief = field(init=False)
    updates: int = field(default=0, init=False)
    _last: Observation | None = field(default=None, init=False)
    _evading_until: int = field(default=-1, init=False)

    def __post_init__(self) -> None:
        self.belief = Belief.uniform(len(self.scenario.policies))

    def observe(self, obs: Observation) -> Belief:
        """Update on ``obs`` if it and the previous turn both showed the hider."""
        prev, self._last = self._last, obs
        world = self.scenario.world
        if obs.hider is None or prev is None or prev.hider is None or prev.t != obs.t - 1:
            return self.belief
        # the hider moved from prev.hider while the seeker stood at obs.seeker
        if world.sees(prev.hider, obs.seeker.cell):
            self._evading_until = obs.t + self.scenario.spec.evasion.steps - 1
        if obs.t <= self._evading_until:
            return self.belief
        like = move_likelihoods(
            self.scenario.policies, world, prev.hider.cell, obs.hider.cell, self.epsilon
        )
        self.belief = bayes_update(self.belief, like)
        self.updates += 1
        return self.belief
