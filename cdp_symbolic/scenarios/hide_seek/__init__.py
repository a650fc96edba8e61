"""Hide-and-seek (paper Sec. 5): grid maps as PDDL, views, hider strategies, CDP maps.

Pipeline: ``load_map`` (``mapfile``) -> ``ground_map`` (the grounded PDDL task indexed by
cells) -> ``build_world`` (move graph, distances, ``visibility_table``) ->
``load_strategy_spec`` -> ``compile_policy`` -> ``cdp_map`` / ``cdp_set`` -> seekers
(``seekers``, ``rhp``) -> ``run_episode`` -> ``experiment`` / ``compile``.
"""

from cdp_symbolic.scenarios.hide_seek.cdp_map import (
    cdp_map,
    cdp_set,
    choose_theta,
    heatmap_png,
    write_heatmap,
)
from cdp_symbolic.scenarios.hide_seek.game import (
    Scenario,
    load_scenario,
    load_world,
    make_scenario,
)
from cdp_symbolic.scenarios.hide_seek.grid import Cell, GridMap, Heading, MapObject
from cdp_symbolic.scenarios.hide_seek.grounded import (
    GridTask,
    IllegalMoveError,
    ground_grid,
    ground_map,
)
from cdp_symbolic.scenarios.hide_seek.hider import HiderState
from cdp_symbolic.scenarios.hide_seek.mapfile import load_map, parse_map
from cdp_symbolic.scenarios.hide_seek.strategies import (
    Evasion,
    HiderPolicy,
    Strategy,
    StrategyBank,
    StrategySpec,
    compile_policies,
    compile_policy,
    load_strategies,
    load_strategy_spec,
)
from cdp_symbolic.scenarios.hide_seek.visibility import VisibilityTable, visibility_table
from cdp_symbolic.scenarios.hide_seek.world import Pose, World, build_world

__all__ = [
    "Cell",
    "Evasion",
    "GridMap",
    "GridTask",
    "Heading",
    "HiderPolicy",
    "HiderState",
    "IllegalMoveError",
    "MapObject",
    "Pose",
    "Scenario",
    "Strategy",
    "StrategyBank",
    "StrategySpec",
    "VisibilityTable",
    "World",
    "build_world",
    "cdp_map",
    "cdp_set",
    "choose_theta",
    "compile_policies",
    "compile_policy",
    "ground_grid",
    "ground_map",
    "heatmap_png",
    "load_map",
    "load_scenario",
    "load_strategies",
    "load_strategy_spec",
    "load_world",
    "make_scenario",
    "parse_map",
    "visibility_table",
    "write_heatmap",
]
