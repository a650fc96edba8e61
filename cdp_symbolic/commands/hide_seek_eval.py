"""``cdp compile`` / ``eval`` / ``play`` on a hide-and-seek map folder (one holding a
``map.txt``): the hide-and-seek entry points of ``scenarios.registry.SCENARIOS``.

``cdp compile domains/hide_and_seek/<map>`` precomputes the CDP map and its heatmap;
``cdp eval domains/hide_and_seek/<map> --episodes 20 --seed S --out DIR`` writes
``results.json``, ``results.md``, ``episodes.jsonl`` and ``results.png`` (time to catch,
mean ± se per method); ``cdp play ... --method cdp --seed S --trial K`` replays episode
``K`` of that run as ASCII frames (``--gif PATH``: an animated GIF, ``--json``: JSON).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cdp_symbolic.commands.output import console, print_json, progress_bar, table


def _scenario(args: argparse.Namespace):
    from cdp_symbolic.scenarios.hide_seek.game import load_scenario

    return load_scenario(
        args.domain_dir, getattr(args, "specs", None), max_ground_actions=args.max_ground_actions
    )


def _methods(text: str | None, option: str = "--methods") -> list[str]:
    from cdp_symbolic.commands.output import parse_methods
    from cdp_symbolic.scenarios.hide_seek.experiment import METHODS
    from cdp_symbolic.scenarios.hide_seek.seekers import SEEKERS

    return parse_methods(text, SEEKERS, METHODS, option)


def _config(scenario, args: argparse.Namespace, methods: list[str]) -> dict:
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
        "rhp": {
            "depth": rhp.depth,
            "lambda_1": rhp.task_weight,
            "lambda_2": rhp.cdp_weight,
            "radius": rhp.radius,
            "prune": rhp.prune,
        },
    }


def compile_hide_and_seek(args: argparse.Namespace) -> int:
    """A map folder (with map.txt): precompute the CDP map and its heatmap."""
    from cdp_symbolic.scenarios.hide_seek.compile import compile_map

    m = compile_map(
        args.domain_dir,
        args.out,
        args.seed,
        args.divergence,
        args.theta,
        args.specs,
        max_ground_actions=args.max_ground_actions,
    )
    if args.json:
        print_json(m)
        return 0
    out = console()
    c = m["cdp"]
    out.print(
        f"[bold]{m['domain']}[/bold]: {m['map']['rows']}x{m['map']['cols']}, "
        f"{m['map']['free_cells']} free cells, {len(m['strategies'])} hider strategies, "
        f"{m['grounding']['actions']} ground actions"
    )
    out.print(
        table(
            None,
            ["strategy", "waypoints", "hides at"],
            [[s["name"], " ".join(s["waypoints"]) or "-", s["hide_at"]] for s in m["strategies"]],
        )
    )
    out.print(
        f"CDP map ({c['divergence']}, {c['pairs']} strategy pairs): M from "
        f"{c['M']['min']:g} to {c['M']['max']:g}; theta {c['theta']:g} "
        f"({c['theta_chosen_by']}): {c['num_cdps']} CDP cells "
        f"(theta 4 would give {c['cdps_at_theta_4']})"
    )
    out.print(f"time {sum(m['timings'].values()):.2f} s; artifacts: {', '.join(m['files'])}")
    return 0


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
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.scenarios.hide_seek import experiment as ex
    from cdp_symbolic.scenarios.hide_seek.render import ascii_frames, gif_bytes, legend, render_all

    methods = _methods(args.method, "--method")
    if len(methods) != 1:
        raise CdpInputError(
            f"expected one method, found {len(methods)}: {args.method}", path="--method"
        )
    (method,) = methods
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
    out.print(
        f"{scenario.world.grid.name}, episode {args.trial} of seed {args.seed}: "
        f"{method} vs hider strategy {res.strategy}: {verdict} "
        f"({res.sightings} sightings)",
        markup=False,
    )
    if args.gif:
        out.print(f"wrote {args.gif}", markup=False)
    return 0
