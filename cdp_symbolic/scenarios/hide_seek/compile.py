"""``cdp-compile`` for a hide-and-seek map: checks, the grounded task, the CDP map.

Reads like a table of contents: each stage is one timed call. The artifacts
(``manifest.json``, ``cdp_map.json``, ``cdp_heatmap.png``) are written together through
one atomic rename; apart from the manifest's ``timings`` they are the same bytes for
the same inputs (the CDP map is exact over every free cell: nothing is sampled, the
seed is recorded only).
"""

from __future__ import annotations

import statistics
from pathlib import Path
from typing import Any

from cdp_symbolic.artifacts import dumps, input_hash, write_dir_atomic
from cdp_symbolic.compiler.pipeline import default_out
from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.grounding.ground import DEFAULT_MAX_GROUND_ACTIONS
from cdp_symbolic.inference.divergence import COUNT_THETA, DIVERGENCES
from cdp_symbolic.scenarios.hide_seek.cdp_map import (
    CDP_SHARE,
    cdp_set,
    choose_theta,
    heatmap_png,
)
from cdp_symbolic.scenarios.hide_seek.game import default_spec_path, load_scenario
from cdp_symbolic.scenarios.hide_seek.grid import GridMap
from cdp_symbolic.scenarios.hide_seek.grounded import GridTask
from cdp_symbolic.timing import Timer

FORMAT = 1
FILES = ("manifest.json", "cdp_map.json", "cdp_heatmap.png")
THETA_RULE = (
    f"count forms: the least integer theta >= {COUNT_THETA:g} leaving at most "
    f"{CDP_SHARE:.0%} of the free cells above it; other divergences: the least M value that does"
)


def compile_map(
    map_dir: Path | str,
    out_dir: Path | str | None,
    seed: int = 0,
    divergence: str | None = None,
    theta: float | None = None,
    spec_path: Path | str | None = None,
    *,
    max_ground_actions: int = DEFAULT_MAX_GROUND_ACTIONS,
) -> dict[str, Any]:
    """Check and compile one map folder; write the artifacts into ``out_dir`` (None:
    ``build/hide_and_seek/<map>`` beside ``domains/``); return the manifest.

    ``divergence`` (default: the spec's, ``disjoint``) and ``theta`` (default: the
    spec's when the divergence is the spec's, else ``choose_theta``) override the spec.
    """
    map_dir = Path(map_dir)
    if divergence is not None and divergence not in DIVERGENCES:
        raise CdpInputError(
            f"unknown divergence {divergence!r}",
            param="divergence",
            hint="choose one of " + ", ".join(DIVERGENCES),
        )
    timer = Timer()
    spec_file = Path(spec_path) if spec_path is not None else default_spec_path(map_dir)
    scenario = load_scenario(
        map_dir,
        spec_file,
        max_ground_actions=max_ground_actions,
        timer=timer,
        divergence=divergence,
    )
    world, spec, policies = scenario.world, scenario.spec, scenario.policies
    values = scenario.m_values
    grid, gt = world.grid, world.pddl
    div = divergence or spec.divergence
    chosen, how = _theta(values, div, theta, spec.divergence, spec.theta, spec_file)
    cdps = cdp_set(values, chosen)
    with timer.stage("heatmap"):
        png = heatmap_png(grid, values, chosen, f"{grid.name}: CDP map ({div}, theta={chosen:g})")
    files = [map_dir / "map.txt", map_dir / "domain.pddl", map_dir / "problem.pddl", spec_file]
    options = {"seed": seed, "divergence": divergence, "theta": theta}
    vals = sorted(values.values())
    manifest: dict[str, Any] = {
        "format": FORMAT,
        "kind": "hide-and-seek",
        "domain": grid.name,
        "input_hash": input_hash(files, options),
        "inputs": [f.name for f in files],
        "options": options,
        "map": {
            "rows": grid.rows,
            "cols": grid.cols,
            "free_cells": len(grid.free),
            "objects": [o.name for o in grid.objects],
            "spots": [n for n, _ in grid.spots],
        },
        "grounding": _grounding_stats(gt),
        "strategies": [
            {
                "name": s.name,
                "waypoints": [grid.cell_name(c) for c in s.waypoints],
                "hide_at": grid.cell_name(s.hide_at),
                "refs": list(s.refs),
            }
            for s in spec.strategies
        ],
        "evasion_steps": spec.evasion.steps,
        "cdp": {
            "divergence": div,
            "pairs": len(policies) * (len(policies) - 1) // 2,
            "theta": chosen,
            "theta_chosen_by": how,
            "theta_rule": THETA_RULE,
            "theta_by_rule": choose_theta(values, div),
            "cdps_at_theta_4": len(cdp_set(values, COUNT_THETA)),
            "M": {
                "min": vals[0],
                "median": statistics.median(vals),
                "max": vals[-1],
                "mean": round(statistics.fmean(vals), 6),
            },
            "num_cdps": len(cdps),
            "cells": [grid.cell_name(c) for c in sorted(cdps)],
        },
        "timings": dict(timer.timings),
        "files": list(FILES),
    }
    out = Path(out_dir) if out_dir is not None else default_out(map_dir)
    write_dir_atomic(
        out,
        {
            "manifest.json": dumps(manifest),
            "cdp_map.json": _map_json(grid, values, div, chosen),
            "cdp_heatmap.png": png,
        },
    )
    return manifest


def _theta(
    values: dict, div: str, given: float | None, spec_div: str, spec_theta: float, spec_file: Path
) -> tuple[float, str]:
    """The threshold and a sentence saying where it came from."""
    if given is not None:
        if DIVERGENCES[div].count_form and given < COUNT_THETA:
            raise CdpInputError(
                f"theta {given:g} is below 4, the paper's least for the count divergence",
                param="theta",
            )
        return float(given), "given (--theta)"
    if div == spec_div:
        return spec_theta, f"the spec ({spec_file.name}, cdp.theta)"
    return choose_theta(values, div), f"the rule ({div} is not the spec's {spec_div})"


def _grounding_stats(gt: GridTask) -> dict[str, Any]:
    acts = gt.task.actions
    return {
        "atoms": len(gt.task.atoms),
        "actions": len(acts),
        "agents": list(gt.task.agents),
        "move_actions": {
            a: sum(x.schema == "move" and x.agent == a for x in acts) for a in gt.task.agents
        },
        "stay_actions": {
            a: sum(x.schema == "stay" and x.agent == a for x in acts) for a in gt.task.agents
        },
        "cells": len(gt.cells),
        "edges": len(gt.weights) // 2,
        "diagonal_edges": sum(w > 1 for w in gt.weights.values()) // 2,
    }


def _map_json(grid: GridMap, values: dict, div: str, theta: float) -> str:
    return dumps(
        {
            "domain": grid.name,
            "divergence": div,
            "theta": theta,
            "M": {grid.cell_name(c): round(values[c], 12) for c in grid.free},
        }
    )
