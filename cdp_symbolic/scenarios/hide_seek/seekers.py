"""The three seekers of Sec. 5.3: ``random-explore``, ``min-distance`` and ``cdp``.

All keep a Bayes belief over the hider's strategies from sightings (``SightingFilter``).

* ``random-explore`` (Baseline 1): walks shortest paths to uniformly drawn free cells.
* ``min-distance`` (Baseline 2): while the hider is visible, RHP with ``lambda_2 = 0``
  (minimise the distance to the hider, scaled by 1 / b(g)); when it disappears, goes
  to where it was last seen, then explores like Baseline 1.
* ``cdp`` (ours, Alg. 3): while the hider is visible, RHP with the CDP cost (Eq. 13);
  if the hider was seen within the last ``D_H - 1`` turns and is hidden now, follows the
  stored action queue; afterwards explores toward hiding places drawn from the belief
  (a place counts as checked once seen empty; all checked -> start over).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.scenarios.hide_seek.belief import DEFAULT_EPSILON, SightingFilter
from cdp_symbolic.scenarios.hide_seek.game import Observation, Scenario
from cdp_symbolic.scenarios.hide_seek.grid import Cell
from cdp_symbolic.scenarios.hide_seek.rhp import RhpConfig, plan
from cdp_symbolic.scenarios.hide_seek.world import Pose, World


def step_to(world: World, src: Cell, dst: Cell, rng: np.random.Generator) -> Cell:
    """One shortest-path step toward ``dst`` (ties drawn with ``rng``)."""
    options = sorted(world.step_towards(src, dst))
    return options[int(rng.integers(len(options)))] if len(options) > 1 else options[0]


@dataclass(slots=True)
class _Seeker:
    scenario: Scenario
    epsilon: float = DEFAULT_EPSILON
    config: RhpConfig = field(default_factory=RhpConfig)
    filter: SightingFilter = field(init=False)
    target: Cell | None = field(default=None, init=False)

    def __post_init__(self) -> None:
        self.reset(None)

    @property
    def belief(self) -> np.ndarray:
        """The current posterior over the bank's strategies (bank order)."""
        return self.filter.belief

    def reset(self, start: Pose | None) -> None:
        self.filter = SightingFilter(self.scenario, self.epsilon)
        self.target = None
        self._reset()

    def _reset(self) -> None:
        pass

    def _wander(self, cell: Cell, rng: np.random.Generator) -> Cell:
        free = self.scenario.world.grid.free
        if len(free) == 1:
            return cell
        while self.target is None or self.target == cell:
            self.target = free[int(rng.integers(len(free)))]
        return step_to(self.scenario.world, cell, self.target, rng)


@dataclass(slots=True)
class RandomExploreSeeker(_Seeker):
    name: str = "random-explore"

    def choose(self, observation: Observation, rng: np.random.Generator) -> Cell:
        self.filter.observe(observation)
        return self._wander(observation.seeker.cell, rng)


@dataclass(slots=True)
class MinDistanceSeeker(_Seeker):
    name: str = "min-distance"
    last_seen: Cell | None = field(default=None, init=False)

    def _reset(self) -> None:
        self.last_seen = None

    def choose(self, observation: Observation, rng: np.random.Generator) -> Cell:
        belief = self.filter.observe(observation)
        here = observation.seeker.cell
        if observation.hider is not None:
            self.last_seen = observation.hider.cell
            best = plan(
                self.scenario,
                observation.seeker,
                observation.hider,
                belief,
                rng,
                self.config,
                use_cdp=False,
            )
            return best.path[0]
        if self.last_seen is not None and self.last_seen != here:
            return step_to(self.scenario.world, here, self.last_seen, rng)
        self.last_seen = None
        return self._wander(here, rng)


@dataclass(slots=True)
class CdpSeeker(_Seeker):
    name: str = "cdp"
    queue: list[Cell] = field(default_factory=list, init=False)
    seen_at: int = field(default=-(10**9), init=False)
    checked: set[Cell] = field(default_factory=set, init=False)

    def _reset(self) -> None:
        self.queue, self.seen_at, self.checked = [], -(10**9), set()

    def choose(self, observation: Observation, rng: np.random.Generator) -> Cell:
        belief = self.filter.observe(observation)
        world, here = self.scenario.world, observation.seeker.cell
        if observation.hider is not None:
            self.seen_at, self.checked = observation.t, set()
            best = plan(
                self.scenario,
                observation.seeker,
                observation.hider,
                belief,
                rng,
                self.config,
                use_cdp=True,
            )
            self.queue = list(best.path[1:])
            self.target = None
            return best.path[0]
        if self.queue and observation.t - self.seen_at <= self.config.depth - 1:
            nxt = self.queue.pop(0)
            if nxt in world.moves(here):
                return nxt
        self.queue = []
        return self._explore(observation.seeker, belief, rng)

    def _explore(self, seeker: Pose, belief: np.ndarray, rng: np.random.Generator) -> Cell:
        """Head for the hiding place of a strategy drawn from the belief."""
        world, policies = self.scenario.world, self.scenario.policies
        for p in policies:
            if world.sees(seeker, p.hide_cell):
                self.checked.add(p.hide_cell)
        if self.target in self.checked:
            self.target = None
        if self.target is None:
            open_ = [i for i, p in enumerate(policies) if p.hide_cell not in self.checked]
            if not open_:
                self.checked, open_ = set(), list(range(len(policies)))
            weights = np.array([belief[i] for i in open_], dtype=float)
            weights = weights / weights.sum() if weights.sum() > 0 else None
            self.target = policies[open_[int(rng.choice(len(open_), p=weights))]].hide_cell
        if self.target == seeker.cell:
            self.checked.add(self.target)
            self.target = None
            return seeker.cell
        return step_to(world, seeker.cell, self.target, rng)


SEEKERS: dict[str, type[_Seeker]] = {
    "random-explore": RandomExploreSeeker,
    "min-distance": MinDistanceSeeker,
    "cdp": CdpSeeker,
}


def make_seeker(name: str, scenario: Scenario, **options: object) -> _Seeker:
    """A fresh seeker from ``SEEKERS`` (options: ``epsilon``, ``config``)."""
    if name not in SEEKERS:
        raise CdpInputError(f"unknown seeker {name!r}", hint="choose one of " + ", ".join(SEEKERS))
    return SEEKERS[name](scenario, **options)  # type: ignore[arg-type]
