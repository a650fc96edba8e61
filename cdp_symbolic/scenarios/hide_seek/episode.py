"""The hide-and-seek episode simulator (Sec. 5.3, SPEC section 7).

Turn-based, one time step = the hider moves, then the seeker moves, each by a ground
PDDL action applied to the bitmask state (``GridTask.move``; an inapplicable move
raises ``IllegalMoveError``). The hider's strategy and both start cells (distinct)
and headings are drawn from the passed Generator unless given. The hider sees the
seeker only in its field of view (then it evades); the seeker is told the hider's pose
only when the hider is in its field of view. The episode ends when both stand on one
cell (capture) or after ``max_steps`` steps.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cdp_symbolic.scenarios.hide_seek.game import Observation, Scenario, SeekerPolicy, sample
from cdp_symbolic.scenarios.hide_seek.grid import Cell, Heading
from cdp_symbolic.scenarios.hide_seek.grounded import IllegalMoveError
from cdp_symbolic.scenarios.hide_seek.hider import HiderState, advance, move_distribution, perceive
from cdp_symbolic.scenarios.hide_seek.world import Pose, World, turn
from cdp_symbolic.stats import mean_se

MAX_STEPS = 100

__all__ = [
    "MAX_STEPS",
    "CatchStats",
    "Chase",
    "EpisodeResult",
    "Frame",
    "IllegalMoveError",
    "catch_time_stats",
    "draw_starts",
    "run_episode",
]


@dataclass(frozen=True, slots=True)
class Frame:
    """One time step: the poses after both moves, the ground actions taken, whether the
    seeker saw the hider before its move, and its belief after that move (if it has one)."""

    hider: Pose
    seeker: Pose
    hider_action: str
    seeker_action: str | None
    seen: bool
    belief: tuple[float, ...] | None = None


@dataclass(frozen=True, slots=True)
class EpisodeResult:
    """``steps`` = time to catch (``max_steps`` when not caught); one frame per step."""

    strategy: str
    caught: bool
    steps: int
    sightings: int
    start: tuple[Pose, Pose]  # (hider, seeker)
    trace: tuple[Frame, ...]


def draw_starts(world: World, rng: np.random.Generator) -> tuple[Pose, Pose]:
    """Distinct uniform start cells and uniform headings for (hider, seeker)."""
    free = world.grid.free
    h = int(rng.integers(len(free)))
    s = int(rng.integers(len(free) - 1))
    s += s >= h
    return (
        Pose(free[h], Heading(int(rng.integers(8)))),
        Pose(free[s], Heading(int(rng.integers(8)))),
    )


class Chase:
    """One hide-and-seek episode in progress: the single loop behind :func:`run_episode`,
    ``cdp eval``, ``cdp play`` and a live ``session.HideSeekSession``.

    Each time step is the hider's move (:meth:`hider_draw` for the simulated hider,
    any legal destination for a person: :meth:`apply_hider`), then, unless the hider
    stepped onto the seeker, the seeker's (:meth:`seeker_decide`, drawn once and kept,
    then :meth:`apply_seeker`). The random draws are those of :func:`run_episode`: the
    strategy and the starts when not given, then per step the simulated hider's draw
    and the seeker's own, in that order, from ``rng``; a person's moves draw nothing.
    """

    def __init__(
        self,
        scenario: Scenario,
        seeker: SeekerPolicy,
        rng: np.random.Generator,
        max_steps: int = MAX_STEPS,
        strategy: int | None = None,
        starts: tuple[Pose, Pose] | None = None,
        simulated_hider: bool = True,
    ) -> None:
        self.scenario, self.seeker, self.rng, self.max_steps = scenario, seeker, rng, max_steps
        self.world = world = scenario.world
        if strategy is None and simulated_hider:
            strategy = int(rng.integers(len(scenario.policies)))
        self.strategy = strategy
        if starts is None:
            starts = draw_starts(world, rng)
        self.starts = starts
        self.state = world.pddl.state(starts[0].cell, starts[1].cell)
        self.hider, self.seeker_pose = HiderState(starts[0]), starts[1]
        seeker.reset(self.seeker_pose)
        self.trace: list[Frame] = []
        self.sightings = 0
        self.t = 0  # time steps begun (the hider's moves)
        self.hider_next = True
        self.caught = False
        self._seen: HiderState | None = None  # the hider after perceiving (this step)
        self._hider_action: str = ""
        self.observation: Observation | None = None  # the seeker's, at its turn
        self.pending: Cell | None = None

    @property
    def finished(self) -> bool:
        """Caught, or ``max_steps`` time steps (both moves) are over."""
        return self.caught or (self.hider_next and self.t >= self.max_steps)

    def hider_moves(self) -> tuple[Cell, ...]:
        """The hider's legal destinations now (neighbours in heading order, then stay)."""
        return self.world.moves(self.hider.cell)

    def _perceive(self) -> HiderState:
        if self._seen is None:
            self._seen = perceive(
                self.world, self.scenario.spec.evasion, self.hider, self.seeker_pose
            )
        return self._seen

    def hider_draw(self) -> Cell:
        """The simulated hider's next cell (its strategy, or evasion when it sees the
        seeker)."""
        if self.strategy is None:
            raise ValueError("a simulated hider needs a strategy")
        seen = self._perceive()
        policy = self.scenario.policies[self.strategy]
        return sample(move_distribution(policy, self.world, seen), self.rng)

    def apply_hider(self, dst: Cell) -> None:
        """Move the hider to ``dst`` (IllegalMoveError if it is not a legal move); the
        seeker's turn follows unless the hider stepped onto it."""
        gt = self.world.pddl
        src = self.hider.cell
        self.state = gt.move(self.state, "hider", dst)
        self.hider = advance(self._perceive(), gt.cell_of(self.state, "hider"))
        self._seen = None
        self._hider_action = gt.task.actions[gt.action[("hider", src, self.hider.cell)]].name
        self.t += 1
        if self.hider.cell == self.seeker_pose.cell:
            self._frame(None, False)
            return
        visible = self.world.sees(self.seeker_pose, self.hider.cell)
        self.sightings += visible
        self.observation = Observation(
            self.t, self.seeker_pose, self.hider.pose if visible else None
        )
        self.hider_next = False

    def seeker_decide(self) -> Cell:
        """The seeker's next cell (chosen once per turn, then kept)."""
        if self.pending is None:
            assert self.observation is not None
            self.pending = self.seeker.choose(self.observation, self.rng)
        return self.pending

    def apply_seeker(self) -> None:
        """Do the seeker's decided move and close the time step."""
        gt = self.world.pddl
        dst = self.seeker_decide()
        try:
            self.state = gt.move(self.state, "seeker", dst)
        except IllegalMoveError as err:
            raise IllegalMoveError(f"seeker {self.seeker.name}: {err}") from err
        src = self.seeker_pose.cell
        action = gt.task.actions[gt.action[("seeker", src, dst)]].name
        self.seeker_pose = turn(self.seeker_pose, gt.cell_of(self.state, "seeker"))
        assert self.observation is not None
        self._frame(action, self.observation.hider is not None)
        self.pending, self.observation = None, None

    def _frame(self, seeker_action: str | None, seen: bool) -> None:
        belief = getattr(self.seeker, "belief", None)
        probs = None if belief is None else tuple(float(b) for b in belief)
        self.trace.append(
            Frame(self.hider.pose, self.seeker_pose, self._hider_action, seeker_action, seen, probs)
        )
        self.caught = self.hider.cell == self.seeker_pose.cell
        self.hider_next = True

    def result(self) -> EpisodeResult:
        name = "" if self.strategy is None else self.scenario.policies[self.strategy].name
        steps = self.t if self.caught else self.max_steps
        return EpisodeResult(
            name, self.caught, steps, self.sightings, self.starts, tuple(self.trace)
        )


def run_episode(
    scenario: Scenario,
    seeker: SeekerPolicy,
    rng: np.random.Generator,
    max_steps: int = MAX_STEPS,
    strategy: int | None = None,
    starts: tuple[Pose, Pose] | None = None,
) -> EpisodeResult:
    """Play one episode; ``strategy`` / ``starts`` (hider, seeker) override the draws."""
    chase = Chase(scenario, seeker, rng, max_steps, strategy, starts)
    while not chase.finished:
        if chase.hider_next:
            chase.apply_hider(chase.hider_draw())
        else:
            chase.apply_seeker()
    return chase.result()


@dataclass(frozen=True, slots=True)
class CatchStats:
    """Time to catch over episodes (Sec. 5.3): mean, standard error, episodes, captures.

    No episodes: all zero (``n = 0``), never NaN.
    """

    mean: float
    se: float
    n: int
    caught: int


def catch_time_stats(results: Sequence[EpisodeResult]) -> CatchStats:
    """Mean time to catch (capped at ``max_steps``) and its standard error
    (``evaluation.metrics.mean_se``, the cooking experiments' rule)."""
    ms = mean_se([r.steps for r in results])
    return CatchStats(ms["mean"], ms["se"], int(ms["n"]), sum(r.caught for r in results))


def cells_of(trace: Sequence[Frame]) -> list[tuple[Cell, Cell]]:
    """The (hider, seeker) cells of a trace."""
    return [(f.hider.cell, f.seeker.cell) for f in trace]
