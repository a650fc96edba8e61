"""Hide-and-seek (paper Sec. 5): grid maps, views, hider strategies and the CDP map.

Pipeline: ``load_map`` (``mapfile``) -> ``build_world`` (graph, distances, ``visibility_table``)
-> ``load_strategy_spec`` -> ``compile_policy`` -> ``cdp_map`` / ``cdp_set``.
"""

from cdp_symbolic.scenarios.hide_seek.cdp_map import (
    DIVERGENCES,
    cdp_map,
    cdp_set,
    write_heatmap,
)
from cdp_symbolic.scenarios.hide_seek.grid import Cell, GridMap, Heading, MapObject
from cdp_symbolic.scenarios.hide_seek.hider import HiderState
from cdp_symbolic.scenarios.hide_seek.mapfile import load_map, parse_map
from cdp_symbolic.scenarios.hide_seek.strategies import (
    Evasion,
    HiderPolicy,
    Strategy,
    StrategySpec,
    compile_policies,
    compile_policy,
    load_strategies,
    load_strategy_spec,
)
from cdp_symbolic.scenarios.hide_seek.visibility import VisibilityTable, visibility_table
from cdp_symbolic.scenarios.hide_seek.world import Pose, World, build_world

__all__ = [
    "DIVERGENCES",
    "Cell",
    "Evasion",
    "GridMap",
    "Heading",
    "HiderPolicy",
    "HiderState",
    "MapObject",
    "Pose",
    "Strategy",
    "StrategySpec",
    "VisibilityTable",
    "World",
    "build_world",
    "cdp_map",
    "cdp_set",
    "compile_policies",
    "compile_policy",
    "load_map",
    "load_strategies",
    "load_strategy_spec",
    "parse_map",
    "visibility_table",
    "write_heatmap",
]
