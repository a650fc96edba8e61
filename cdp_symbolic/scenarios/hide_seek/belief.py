"""The seeker's belief over hider strategies: the core Bayes filter fed with sightings.

``b(g) <- pi_g(observed move | cell) b(g) / Z`` (Eq. 4/7 with the Alg. 3 marginal) is
``cdp_symbolic.inference.belief.update`` on the ``StrategyBank``, applied on turns
where the seeker saw the hider both before and after its move. Moves the seeker knows
to be evasive (it was in the hider's view when the hider moved, or within
``Evasion.steps`` turns after that) are the same under every strategy and are skipped.
``epsilon`` mixes a uniform choice over the legal moves into each ``pi_g`` (a hider off
its model, e.g. evading unseen); with ``epsilon = 0`` every strategy can get
likelihood 0, and then the core filter keeps the belief and flags it: never NaN.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cdp_symbolic.inference.belief import likelihoods, uniform, update
from cdp_symbolic.scenarios.hide_seek.game import Observation, Scenario
from cdp_symbolic.scenarios.hide_seek.grid import Cell
from cdp_symbolic.scenarios.hide_seek.strategies import StrategyBank
from cdp_symbolic.scenarios.hide_seek.world import World

DEFAULT_EPSILON = 0.05


def live(belief: np.ndarray, prune: float = 0.0) -> list[int]:
    """Strategies with ``b > 0`` and ``b >= prune * max b``."""
    best = float(belief.max())
    return [i for i, b in enumerate(belief.tolist()) if b > 0 and b >= prune * best]


def top(belief: np.ndarray, k: int = 1) -> list[int]:
    """The ``k`` most likely strategies (ties: bank order)."""
    return sorted(range(len(belief)), key=lambda i: (-belief[i], i))[:k]


def move_likelihoods(
    bank: StrategyBank, world: World, src: Cell, dst: Cell, epsilon: float
) -> np.ndarray:
    """``(1 - eps) pi_g(dst | src) + eps / |legal moves|`` for every strategy g (core)."""
    return likelihoods(
        bank,
        bank.index[dst],
        bank.index[src],
        epsilon,
        len(world.moves(src)),
    )


@dataclass(slots=True)
class SightingFilter:
    """Feeds consecutive sightings into the core update (mutable: one per episode).

    ``updates`` counts Bayes steps, ``inconsistent`` those where every strategy had
    likelihood 0 (the belief was kept).
    """

    scenario: Scenario
    epsilon: float = DEFAULT_EPSILON
    belief: np.ndarray = field(init=False)
    updates: int = field(default=0, init=False)
    inconsistent: int = field(default=0, init=False)
    _last: Observation | None = field(default=None, init=False)
    _evading_until: int = field(default=-1, init=False)

    def __post_init__(self) -> None:
        self.belief = uniform(self.scenario.bank)

    def observe(self, obs: Observation) -> np.ndarray:
        """Update on ``obs`` if it and the previous turn both showed the hider."""
        prev, self._last = self._last, obs
        world, bank = self.scenario.world, self.scenario.bank
        if obs.hider is None or prev is None or prev.hider is None or prev.t != obs.t - 1:
            return self.belief
        # the hider moved from prev.hider while the seeker stood at obs.seeker
        if world.sees(prev.hider, obs.seeker.cell):
            self._evading_until = obs.t + self.scenario.spec.evasion.steps - 1
        if obs.t <= self._evading_until:
            return self.belief
        src, dst = prev.hider.cell, obs.hider.cell
        step = update(
            bank,
            self.belief,
            bank.index[dst],
            bank.index[src],
            self.epsilon,
            len(world.moves(src)),
        )
        self.belief = step.belief
        self.updates += 1
        self.inconsistent += step.inconsistent
        return self.belief
