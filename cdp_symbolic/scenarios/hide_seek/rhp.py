"""Receding-horizon seeker planning for hide-and-seek (Alg. 3, Eq. 12-13).

For every live hider policy g a tree alternates seeker levels (every ground move
action applicable to the seeker, ``World.moves``) and
hider levels (one move sampled from g's behaviour, including the evasive manoeuvre
when the imagined seeker is in the hider's view), ``depth`` rounds deep. A leaf costs

    J = (lambda_1 C_task + lambda_2 C_CDP) / b(g)                         (Eq. 13)

with ``C_task`` the seeker-hider shortest-path distance and ``C_CDP`` the distance from
the hider's leaf cell to the nearest CDP within ``radius`` of the hider's current cell
(Eq. 12; 0 when there is none). A capture is a leaf with ``J = 0``; ties go to the
earlier capture, then to the more likely g. The plan is the path of the cheapest leaf.

Identical states are expanded once per level: states are merged on (seeker cell, hider
state), keeping the seeker heading of the first path that got there.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cdp_symbolic.scenarios.hide_seek.belief import live
from cdp_symbolic.scenarios.hide_seek.game import Scenario, sample
from cdp_symbolic.scenarios.hide_seek.grid import Cell
from cdp_symbolic.scenarios.hide_seek.hider import HiderState, advance, move_distribution, perceive
from cdp_symbolic.scenarios.hide_seek.world import Pose, turn


@dataclass(frozen=True, slots=True)
class RhpConfig:
    """Tree depth ``D_H`` (paper: 5), weights ``lambda_1, lambda_2``, CDP radius, pruning.

    Policies with ``b(g) < prune * max b`` are skipped as well as those with ``b = 0``.
    """

    depth: int = 5
    task_weight: float = 1.0
    cdp_weight: float = 1.0
    radius: float = 5.0
    prune: float = 0.05


@dataclass(frozen=True, slots=True)
class Plan:
    """The seeker cells of the best leaf's path (``path[0]`` is the move to make now)."""

    path: tuple[Cell, ...]
    cost: float
    strategy: int
    captures: bool = False


_Key = tuple[Cell, HiderState]  # (seeker cell, hider state)
_Rank = tuple[float, int, float, int]  # (J, depth, -b(g), first move)


@dataclass(slots=True)
class _Node:
    seeker: Pose
    hider: HiderState
    firsts: int  # bitmask over the root's moves that reach this node
    parents: dict[int, _Key | None] = field(default_factory=dict)


@dataclass(slots=True)
class _Best:
    rank: _Rank
    strategy: int
    levels: list[dict[_Key, _Node]]
    key: _Key


def plan(
    scenario: Scenario,
    seeker: Pose,
    hider: Pose,
    belief: np.ndarray,
    rng: np.random.Generator,
    config: RhpConfig = RhpConfig(),
    use_cdp: bool = True,
) -> Plan:
    """The best seeker path from the current poses (``use_cdp=False``: ``lambda_2 = 0``)."""
    dist = scenario.world.dist
    near = [c for c in sorted(scenario.cdp_cells) if dist[hider.cell][c] <= config.radius]
    c_cdp: dict[Cell, float] = {}

    def leaf_cost(seeker_cell: Cell, hider_cell: Cell, b: float) -> float:
        """Eq. 13; ``C_CDP`` (Eq. 12) is 0 without a CDP in the radius."""
        if hider_cell not in c_cdp:
            c_cdp[hider_cell] = min((dist[hider_cell][c] for c in near), default=0.0)
        cdp = config.cdp_weight * c_cdp[hider_cell] if use_cdp else 0.0
        return (config.task_weight * dist[seeker_cell][hider_cell] + cdp) / b

    best: _Best | None = None
    evasive: dict[HiderState, HiderState] = {}  # the manoeuvre is the same under every g
    for g in live(belief, config.prune):
        found = _grow(
            scenario,
            g,
            float(belief[g]),
            seeker,
            HiderState(hider),
            config.depth,
            rng,
            evasive,
            leaf_cost,
        )
        if found is not None and (best is None or found.rank < best.rank):
            best = found
    if best is None:  # no live policy: stand still
        return Plan((seeker.cell,), float("inf"), -1)
    cost, bit = best.rank[0], best.rank[3]
    path: list[Cell] = []
    node_key: _Key | None = best.key
    for level in reversed(best.levels):
        assert node_key is not None
        path.append(node_key[0])
        node_key = level[node_key].parents[bit]
    return Plan(tuple(reversed(path)), cost, best.strategy, captures=cost == 0.0)


def _grow(
    scenario: Scenario,
    g: int,
    b: float,
    seeker: Pose,
    hider: HiderState,
    depth_limit: int,
    rng: np.random.Generator,
    evasive: dict[HiderState, HiderState],
    leaf_cost: Callable[[Cell, Cell, float], float],
) -> _Best | None:
    """Grow the tree under hider policy ``g``; the cheapest leaf, level by level."""
    world, policy, evasion = scenario.world, scenario.policies[g], scenario.spec.evasion
    cache: dict[HiderState, HiderState] = {}
    levels: list[dict[_Key, _Node]] = []
    frontier = {(seeker.cell, hider): _Node(seeker, hider, 0)}
    best: _Best | None = None
    for depth in range(1, depth_limit + 1):
        level: dict[_Key, _Node] = {}
        for key, node in frontier.items():
            for k, dst in enumerate(world.moves(node.seeker.cell)):
                firsts = 1 << k if depth == 1 else node.firsts
                pose = turn(node.seeker, dst)
                if dst == node.hider.cell:
                    new_h = node.hider  # the seeker steps onto the hider
                else:
                    seen = perceive(world, evasion, node.hider, pose)
                    memo = evasive if seen.evade_left else cache
                    new_h = memo.get(seen)
                    if new_h is None:
                        step = sample(move_distribution(policy, world, seen), rng)
                        new_h = memo[seen] = advance(seen, step)
                child_key = (dst, new_h)
                child = level.get(child_key)
                if child is None:
                    child = level[child_key] = _Node(pose, new_h, 0)
                added = firsts & ~child.firsts
                child.firsts |= firsts
                for bit in _bits(added):
                    child.parents[bit] = None if depth == 1 else key
                caught = new_h.cell == dst
                if not added or not (caught or depth == depth_limit):
                    continue
                cost = 0.0 if caught else leaf_cost(dst, new_h.cell, b)
                for bit in _bits(added):
                    rank = (cost, depth, -b, bit)
                    if best is None or rank < best.rank:
                        best = _Best(rank, g, levels + [level], child_key)
        levels.append(level)
        # captured states are leaves: do not expand them further
        frontier = {k: n for k, n in level.items() if n.hider.cell != k[0]}
    return best


def _bits(mask: int) -> list[int]:
    out, i = [], 0
    while mask:
        if mask & 1:
            out.append(i)
        mask >>= 1
        i += 1
    return out
