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
from cdp_symbolic.scenarios.hide_seek.hider import HiderState, advance, hider_turn_distribution
from cdp_symbolic.scenarios.hide_seek.world import Pose, World, turn
from cdp_symbolic.stats import mean_se

MAX_STEPS = 100

__all__ = [
    "MAX_STEPS",
    "CatchStats",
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


def run_episode(
    scenario: Scenario,
    seeker: SeekerPolicy,
    rng: np.random.Generator,
    max_steps: int = MAX_STEPS,
    strategy: int | None = None,
    starts: tuple[Pose, Pose] | None = None,
) -> EpisodeResult:
    """Play one episode; ``strategy`` / ``starts`` (hider, seeker) override the draws."""
    world, evasion = scenario.world, scenario.spec.evasion
    gt, actions = world.pddl, world.pddl.task.actions
    g = int(rng.integers(len(scenario.policies))) if strategy is None else strategy
    policy = scenario.policies[g]
    if starts is None:
        starts = draw_starts(world, rng)
    state = gt.state(starts[0].cell, starts[1].cell)
    hider, seeker_pose = HiderState(starts[0]), starts[1]
    seeker.reset(seeker_pose)
    trace: list[Frame] = []
    sightings = 0
    for t in range(1, max_steps + 1):
        seen, dist = hider_turn_distribution(policy, world, evasion, hider, seeker_pose)
        src = hider.cell
        state = gt.move(state, "hider", sample(dist, rng))
        hider = advance(seen, gt.cell_of(state, "hider"))
        hider_action = actions[gt.action[("hider", src, hider.cell)]].name
        seeker_action, visible = None, False
        if hider.cell != seeker_pose.cell:
            visible = world.sees(seeker_pose, hider.cell)
            sightings += visible
            obs = Observation(t, seeker_pose, hider.pose if visible else None)
            dst = seeker.choose(obs, rng)
            try:
                state = gt.move(state, "seeker", dst)
            except IllegalMoveError as err:
                raise IllegalMoveError(f"seeker {seeker.name}: {err}") from err
            seeker_action = actions[gt.action[("seeker", seeker_pose.cell, dst)]].name
            seeker_pose = turn(seeker_pose, gt.cell_of(state, "seeker"))
        belief = getattr(seeker, "belief", None)
        probs = None if belief is None else tuple(float(b) for b in belief)
        trace.append(Frame(hider.pose, seeker_pose, hider_action, seeker_action, visible, probs))
        if hider.cell == seeker_pose.cell:
            return EpisodeResult(policy.name, True, t, sightings, starts, tuple(trace))
    return EpisodeResult(policy.name, False, max_steps, sightings, starts, tuple(trace))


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
