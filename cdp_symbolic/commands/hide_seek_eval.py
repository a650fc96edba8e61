"""``cdp eval`` / ``cdp play`` on a hide-and-seek map folder (one holding a ``map.txt``).

``cdp eval domains/hide_and_seek/<map> --episodes 20 --seed S --out DIR`` writes
``results.json``, ``results.md``, ``episodes.jsonl`` and ``results.png`` (time to catch,
mean ± se per method); ``cdp play ... --method cdp --seed S --trial K`` replays episode
``K`` of that run as ASCII frames (``--gif PATH``: an animated GIF, ``--json``: JSON).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cdp_symbolic.commands.output import console, print_json, progress_bar


def _scenario(args: argparse.Namespace):  # noqa: ANN202 - Scenario, imported lazily
    from cdp_symbolic.scenarios.hide_seek.game import load_scenario

    return load_scenario(args.domain_dir, getattr(args, "specs", None),
                         max_ground_actions=args.max_ground_actions)


def _methods(text: str | None) -> list[str]:
    from cdp_symbolic.commands.output import parse_methods
    from cdp_symbolic.scenarios.hide_seek.experiment import METHODS
    from cdp_symbolic.scenarios.hide_seek.seekers import SEEKERS

    return parse_methods(text, SEEKERS, METHODS)


def _config(scenario, args: argparse.Namespace, methods: list[str]) -> dict:  # noqa: ANN001
    from cdp_symbolic.scenarios.hide_seek.belief import DEFAULT_EPSILON
    from cdp_symbolic.scenarios.hide_seek.episode import MAX_STEPS
    from cdp_symbolic.scenarios.hide_seek.rhp import RhpConfig

    rhp = RhpConfig()
    spec = scenario.spec
    return {
        "domain": scenario.world.grid.name,
        "spec": Path(spec.source).name if spec.source else None,
        "methods": methods,
        "episodes": args.episodes,
        "seed": args.seed,
        "max_steps": MAX_STEPS,
        "strategies": list(scenario.names),
        "divergence": spec.divergence,
        "theta": spec.theta,
        "num_cdps": len(scenario.cdp_cells),
        "evasion_steps": spec.evasion.steps,
        "epsilon": DEFAULT_EPSILON,
        "rhp": {"depth": rhp.depth, "lambda_1": rhp.task_weight, "lambda_2": rhp.cdp_weight,
                "radius": rhp.radius, "prune": rhp.prune},
    }


def run_hide_and_seek(args: argparse.Namespace) -> int:
    """Every method on the same ``--episodes`` draws of ``--seed``; write the four files."""
    from cdp_symbolic.artifacts import dumps, jsonl, write_dir_atomic
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.scenarios.hide_seek import experiment as ex

    methods = _methods(args.methods)
    if args.episodes < 1:
        raise CdpInputError(f"expected --episodes >= 1, found {args.episodes}", path="--episodes")
    if args.workers < 1:
        raise CdpInputError(f"expected --workers >= 1, found {args.workers}", path="--workers")
    scenario = _scenario(args)
    draws = ex.draw_episodes(scenario, args.episodes, args.seed)
    with progress_bar() as prog:
        records = ex.run_experiment(scenario, methods, draws, args.seed, args.workers, prog)
    res = ex.results(records, methods, _config(scenario, args, methods))
    files: dict[str, str | bytes] = {
        "results.json": dumps(res),
        "results.md": ex.markdown(res),
        "episodes.jsonl": jsonl(ex.record_json(scenario, r) for r in records),
        "results.png": ex.bar_chart(res),
    }
    write_dir_atomic(Path(args.out), files)
    out = console()
    out.print(ex.markdown(res), markup=False)
    out.print(f"wrote {', '.join(files)} to {args.out}", markup=False)
    return 0


def play_hide_and_seek(args: argparse.Namespace) -> int:
    """Episode ``--trial`` of ``--seed`` (as in ``cdp eval``) with ``--method``."""
    from cdp_symbolic.artifacts import write_file_atomic
    from cdp_symbolic.scenarios.hide_seek import experiment as ex
    from cdp_symbolic.scenarios.hide_seek.render import ascii_frames, gif_bytes, legend, render_all

    (method,) = _methods(args.method)
    scenario = _scenario(args)
    draw = ex.draw_episodes(scenario, args.trial + 1, args.seed)[args.trial]
    rec = ex.play(scenario, method, draw, args.seed)
    if args.gif:
        write_file_atomic(Path(args.gif), gif_bytes(scenario, rec.result))
    if args.json:
        print_json(ex.record_json(scenario, rec))
        return 0
    res = rec.result
    out = console()
    out.print(legend(scenario), markup=False)
    out.print(render_all(ascii_frames(scenario, res)), markup=False)
    verdict = f"caught after {res.steps} steps" if res.caught else f"not caught in {res.steps}"
    out.print(f"{scenario.world.grid.name}, episode {args.trial} of seed {args.seed}: "
              f"{method} vs hider strategy {res.strategy}: {verdict} "
              f"({res.sightings} sightings)", markup=False)
    if args.gif:
        out.print(f"wrote {args.gif}", markup=False)
    return 0
