"""The hider's full behaviour: its strategy's policy plus the fixed evasive manoeuvre.

When the hider sees the seeker (the seeker's cell is in the hider's field of view at
the start of the hider's turn) it remembers the seeker's pose and evades for
``Evasion.steps`` moves: each move goes to a legal cell (neighbour or stay, never the
seeker's cell) that is out of that pose's view if any is, and among those to one
farthest from the seeker; ties share the probability equally. Seeing the seeker again
restarts the manoeuvre. Afterwards the hider resumes its strategy from wherever it
stands (the policy is Markov in the cell, Sec. 5 / Fig. "mpc" t2-t4).

The manoeuvre is the same under every strategy, so evasive moves carry no evidence
about the strategy.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from cdp_symbolic.scenarios.hide_seek.grid import Cell
from cdp_symbolic.scenarios.hide_seek.strategies import Evasion, HiderPolicy
from cdp_symbolic.scenarios.hide_seek.world import TIE_EPS, Pose, World, turn


@dataclass(frozen=True, slots=True)
class HiderState:
    """Hider pose plus its evasion memory: moves left and the seeker pose it fled."""

    pose: Pose
    evade_left: int = 0
    threat: Pose | None = None

    @property
    def cell(self) -> Cell:
        return self.pose.cell


def evasive_moves(world: World, cell: Cell, threat: Pose) -> dict[Cell, float]:
    """The evasive move distribution from ``cell`` away from the seeker pose ``threat``."""
    options = [n for n in world.moves(cell) if n != threat.cell] or [cell]
    far = world.dist[threat.cell]

    def key(n: Cell) -> tuple[bool, float]:
        return (not world.sees(threat, n), far[n])

    best = max(key(n) for n in options)
    tied = [n for n in options if key(n)[0] == best[0] and abs(key(n)[1] - best[1]) <= TIE_EPS]
    return {n: 1.0 / len(tied) for n in tied}


def perceive(world: World, evasion: Evasion, state: HiderState, seeker: Pose) -> HiderState:
    """Start (or restart) the manoeuvre if the hider sees the seeker now."""
    if world.sees(state.pose, seeker.cell):
        return replace(state, evade_left=evasion.steps, threat=seeker)
    return state


def move_distribution(policy: HiderPolicy, world: World, state: HiderState) -> dict[Cell, float]:
    """Next-cell distribution of a hider that has already perceived (see ``perceive``)."""
    if state.evade_left > 0 and state.threat is not None:
        return evasive_moves(world, state.cell, state.threat)
    return policy.distribution(state.cell)


def advance(state: HiderState, dst: Cell) -> HiderState:
    """Move to ``dst``; one evasive move is used up if the hider was evading."""
    left = max(state.evade_left - 1, 0)
    return HiderState(turn(state.pose, dst), left, state.threat if left else None)


def hider_turn_distribution(
    policy: HiderPolicy, world: World, evasion: Evasion, state: HiderState, seeker: Pose
) -> tuple[HiderState, dict[Cell, float]]:
    """``perceive`` then ``move_distribution``: the state to ``advance`` and the moves."""
    seen = perceive(world, evasion, state, seeker)
    return seen, move_distribution(policy, world, seen)
