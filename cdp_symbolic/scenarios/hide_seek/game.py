"""What a hide-and-seek game is made of, and the seeker's side of the interface.

``Scenario`` bundles a map's world (grounded PDDL task, graph, views), its strategy
bank (compiled), the evasive manoeuvre and the precomputed CDP map; ``SeekerPolicy`` is
what the episode simulator drives.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from cdp_symbolic.grounding.ground import DEFAULT_MAX_GROUND_ACTIONS
from cdp_symbolic.layout import map_spec
from cdp_symbolic.scenarios.hide_seek.cdp_map import cdp_map, cdp_set
from cdp_symbolic.scenarios.hide_seek.grid import Cell
from cdp_symbolic.scenarios.hide_seek.grounded import ground_map
from cdp_symbolic.scenarios.hide_seek.mapfile import load_map
from cdp_symbolic.scenarios.hide_seek.strategies import (
    HiderPolicy,
    StrategyBank,
    StrategySpec,
    compile_policies,
    load_strategy_spec,
)
from cdp_symbolic.scenarios.hide_seek.world import Pose, World, build_world
from cdp_symbolic.timing import Timer


@dataclass(frozen=True, slots=True, eq=False)
class Scenario:
    """A map with its hider bank and precomputed CDPs (``S_CDP(empty)``, Alg. 3 input)."""

    world: World
    spec: StrategySpec
    policies: tuple[HiderPolicy, ...]
    m_values: dict[Cell, float]
    cdp_cells: frozenset[Cell]
    bank: StrategyBank = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "bank", StrategyBank(self.policies, self.world.vis.cells))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.policies)


def default_spec_path(map_dir: Path | str) -> Path:
    """``domains/<d>/<map>/`` -> ``htn_specs/<d>/<map>.yaml`` (:func:`layout.map_spec`)."""
    return map_spec(map_dir)


def make_scenario(world: World, spec: StrategySpec) -> Scenario:
    """Compile the strategies; the CDP map with the spec's divergence and theta."""
    policies = tuple(compile_policies(list(spec.strategies), world))
    values = cdp_map(world, policies, spec.divergence)
    return Scenario(world, spec, policies, values, cdp_set(values, spec.theta))


def load_world(
    map_dir: Path | str, *, max_ground_actions: int = DEFAULT_MAX_GROUND_ACTIONS
) -> World:
    """``map.txt`` plus the grounded ``domain.pddl`` / ``problem.pddl`` of the folder."""
    grid = load_map(map_dir)
    return build_world(grid, ground_map(map_dir, grid, max_ground_actions=max_ground_actions))


def load_scenario(
    map_dir: Path | str,
    spec_path: Path | str | None = None,
    *,
    max_ground_actions: int = DEFAULT_MAX_GROUND_ACTIONS,
    timer: Timer | None = None,
    divergence: str | None = None,
) -> Scenario:
    """Load map, PDDL, views, strategies (default: ``default_spec_path``) and the CDP map,
    each a ``timer`` stage (``cdp-compile`` passes its own). ``divergence`` overrides the
    spec's for the CDP map's values; the scenario's CDP cells keep the spec's theta."""
    timer = timer or Timer()
    with timer.stage("map"):
        grid = load_map(map_dir)
    with timer.stage("ground"):
        gt = ground_map(map_dir, grid, max_ground_actions=max_ground_actions)
    with timer.stage("visibility"):
        world = build_world(grid, gt)
    with timer.stage("strategies"):
        spec = load_strategy_spec(spec_path or default_spec_path(map_dir), grid, world.vis)
        policies = tuple(compile_policies(list(spec.strategies), world))
    with timer.stage("cdp map"):
        values = cdp_map(world, policies, divergence or spec.divergence)
    return Scenario(world, spec, policies, values, cdp_set(values, spec.theta))


@dataclass(frozen=True, slots=True)
class Observation:
    """What the seeker knows at its turn ``t``: its own pose and, if in view, the hider's."""

    t: int
    seeker: Pose
    hider: Pose | None


class SeekerPolicy(Protocol):
    """A seeker: ``reset`` before an episode, then one ``choose`` per turn."""

    name: str

    def reset(self, start: Pose) -> None: ...

    def choose(self, observation: Observation, rng: np.random.Generator) -> Cell:
        """The next cell: a neighbour of ``observation.seeker.cell`` or that cell."""
        ...


def sample(dist: dict[Cell, float], rng: np.random.Generator) -> Cell:
    """Draw a cell; keys are sorted first so the same seed gives the same draw."""
    cells = sorted(dist)
    if len(cells) == 1:
        return cells[0]
    probs = np.array([dist[c] for c in cells], dtype=float)
    return cells[int(rng.choice(len(cells), p=probs / probs.sum()))]
