"""The hide-and-seek episode simulator (Sec. 5.3, SPEC section 7).

Turn-based, one time step = the hider moves, then the seeker moves. The hider's
strategy and both start cells (distinct) and headings are drawn from the passed
Generator. The hider sees the seeker only in its field of view (then it evades);
the seeker is told the hider's pose only when the hider is in its field of view. The
episode ends when both stand on one cell (capture) or after ``max_steps`` steps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cdp_symbolic.errors import CdpError
from cdp_symbolic.scenarios.hide_seek.game import Observation, Scenario, SeekerPolicy, sample
from cdp_symbolic.scenarios.hide_seek.grid import Cell, Heading
from cdp_symbolic.scenarios.hide_seek.hider import HiderState, advance, hider_turn_distribution
from cdp_symbolic.scenarios.hide_seek.world import Pose, turn

MAX_STEPS = 100


class IllegalMoveError(CdpError):
    """A seeker asked for a cell that is not a neighbour of (or equal to) its own."""


@dataclass(frozen=True, slots=True)
class EpisodeResult:
    """``steps`` = time to catch (``max_steps`` when not caught); ``trace`` per step."""

    strategy: str
    caught: bool
    steps: int
    sightings: int
    trace: tuple[tuple[Pose, Pose], ...]  # (hider, seeker) poses after each step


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
    g = int(rng.integers(len(scenario.policies))) if strategy is None else strategy
    policy = scenario.policies[g]
    if starts is None:
        free = world.grid.free
        h = int(rng.integers(len(free)))
        s = int(rng.integers(len(free) - 1))
        s += s >= h  # distinct cells
        starts = (
            Pose(free[h], Heading(int(rng.integers(8)))),
            Pose(free[s], Heading(int(rng.integers(8)))),
        )
    hider, seeker_pose = HiderState(starts[0]), starts[1]
    seeker.reset(seeker_pose)
    trace: list[tuple[Pose, Pose]] = []
    sightings = 0
    for t in range(1, max_steps + 1):
        seen, dist = hider_turn_distribution(policy, world, evasion, hider, seeker_pose)
        hider = advance(seen, sample(dist, rng))
        if hider.cell != seeker_pose.cell:
            visible = world.sees(seeker_pose, hider.cell)
            sightings += visible
            obs = Observation(t, seeker_pose, hider.pose if visible else None)
            dst = seeker.choose(obs, rng)
            if dst not in world.moves(seeker_pose.cell):
                raise IllegalMoveError(f"seeker {seeker.name} moved {seeker_pose.cell} -> {dst}")
            seeker_pose = turn(seeker_pose, dst)
        trace.append((hider.pose, seeker_pose))
        if hider.cell == seeker_pose.cell:
            return EpisodeResult(policy.name, True, t, sightings, tuple(trace))
    return EpisodeResult(policy.name, False, max_steps, sightings, tuple(trace))


def catch_time_stats(results: Sequence[EpisodeResult]) -> tuple[float, float]:
    """Mean time to catch and its standard error (Sec. 5.3 metric)."""
    steps = [r.steps for r in results]
    n = len(steps)
    if n == 0:
        return math.nan, math.nan
    mean = sum(steps) / n
    if n == 1:
        return mean, 0.0
    var = sum((x - mean) ** 2 for x in steps) / (n - 1)
    return mean, math.sqrt(var / n)


def cells_of(trace: Sequence[tuple[Pose, Pose]]) -> list[tuple[Cell, Cell]]:
    """The (hider, seeker) cells of a trace."""
    return [(h.cell, s.cell) for h, s in trace]
