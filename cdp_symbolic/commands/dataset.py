"""``cdp dataset DOMAIN_DIR --per-goal N --seed S --out DIR``: predictor training data.

``--switch-prob p [--max-switches K]``: a sampled human who may change goal, with
the switch points and the exact switching-filter posteriors (docs/switching.md).

``--joint [--robots cdp,recursive-bayes,passive]``: the human-only steps of simulated
collaborative episodes, with the exact joint-filter posteriors, the robot methods
cycled over episodes (docs/learned-belief.md).
"""

from __future__ import annotations

import argparse

from cdp_symbolic.commands.output import console, print_json, progress_bar, table


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("domain_dir")
    p.add_argument(
        "--per-goal", type=int, default=10_000, help="uniform sequences per goal (paper: 10,000)"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--format", choices=["jsonl", "parquet"], default="jsonl", help="parquet needs pyarrow"
    )
    p.add_argument(
        "--workers", type=int, default=1, help="processes (the bytes do not depend on it)"
    )
    p.add_argument("--val-fraction", type=float, default=0.2)
    p.add_argument(
        "--switch-prob",
        type=float,
        default=0.0,
        help="before each step the human switches goal with this probability, to "
        "a goal drawn uniformly from the other goals it can still complete; "
        "posteriors use the switching filter with this hazard (default 0: "
        "one goal, today's data)",
    )
    p.add_argument(
        "--max-switches",
        type=int,
        default=1,
        help="at most this many switches per sequence (default 1; only with --switch-prob)",
    )
    p.add_argument(
        "--joint",
        action="store_true",
        help="sequences from simulated joint episodes: the human's steps only, "
        "with the joint filter's exact posteriors (robot steps change the "
        "done-set, they are not evidence); JSONL only",
    )
    p.add_argument(
        "--robots",
        default=None,
        help="with --joint: comma-separated robot methods, cycled over the "
        "episodes (default cdp,recursive-bayes,passive)",
    )
    p.add_argument(
        "--from-sessions",
        metavar="DIR",
        help="label real people's traces (a cdp sessions export folder) with the exact "
        "joint filter, in --joint's schema (docs/live.md)",
    )
    p.add_argument("--specs")
    p.add_argument("--json", action="store_true", help="print the dataset card as JSON")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from cdp_symbolic.compiler.pipeline import load
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.learning.dataset import Format, build_dataset
    from cdp_symbolic.learning.predictor import domain_hash

    if args.from_sessions:
        from cdp_symbolic.commands.sessions import dataset_from_sessions

        return dataset_from_sessions(args)
    if args.robots is not None and not args.joint:
        raise CdpInputError("--robots needs --joint", path="--robots")
    if args.joint:
        return _run_joint(args)
    dom = load(args.domain_dir, args.specs, max_ground_actions=args.max_ground_actions)
    with progress_bar() as progress:
        card = build_dataset(
            dom.bank,
            Path(args.out),
            per_goal=args.per_goal,
            seed=args.seed,
            domain=dom.name,
            domain_hash=domain_hash(dom),
            fmt=Format(args.format),
            workers=args.workers,
            val_fraction=args.val_fraction,
            progress=progress,
            switch_prob=args.switch_prob,
            max_switches=args.max_switches,
        )
    if args.json:
        print_json(card)
        return 0
    c = card["counts"]
    out = console()
    out.print(_splits(card, args.out))
    out.print(
        f"{len(card['goals'])} goals x {card['per_goal']} sequences, mean length "
        f"{card['mean_length']:.2f} steps, seed {card['seed']}, {card['seconds']:.1f} s "
        f"with {card['workers']} worker(s)"
    )
    if "switches" in card:
        sw = card["switches"]
        n = c["train"] + c["val"]
        out.print(
            f"switching human: p = {sw['switch_prob']:g} per step, at most "
            f"{sw['max_switches']} switch(es); {sw['sequences_with_a_switch']} of {n} "
            f"sequences switched ({sw['total']} switches); posteriors: switching filter "
            f"with hazard {sw['hazard']:g}"
        )
    return 0


def _run_joint(args: argparse.Namespace) -> int:
    from pathlib import Path

    from cdp_symbolic.baselines.registry import ALIASES, METHODS, resolve
    from cdp_symbolic.commands.output import parse_methods
    from cdp_symbolic.compiler.pipeline import load
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.learning.joint import JOINT_ROBOTS, build_joint_dataset
    from cdp_symbolic.learning.predictor import domain_hash

    if args.format != "jsonl":
        raise CdpInputError(
            "--joint writes JSONL only (the Parquet schema has no robot or "
            "turns); use --format jsonl",
            path="--format",
        )
    if args.switch_prob > 0.0:
        raise CdpInputError(
            "--joint and --switch-prob do not combine (the simulated human keeps one goal)",
            path="--switch-prob",
        )
    if args.robots is not None and not args.robots.strip():
        raise CdpInputError("no robot method given", path="--robots")
    robots = parse_methods(args.robots, [*METHODS, *ALIASES], JOINT_ROBOTS, option="--robots")
    out = console()
    names = []
    for m in robots:
        name, notice = resolve(m)
        if notice:
            out.print(notice)
        names.append(name)
    dom = load(args.domain_dir, args.specs, max_ground_actions=args.max_ground_actions)
    with progress_bar() as progress:
        card = build_joint_dataset(
            dom.task,
            dom.bank,
            Path(args.out),
            per_goal=args.per_goal,
            seed=args.seed,
            domain=dom.name,
            domain_hash=domain_hash(dom),
            robots=tuple(names),
            workers=args.workers,
            val_fraction=args.val_fraction,
            progress=progress,
        )
    if args.json:
        print_json(card)
        return 0
    out.print(_splits(card, args.out))
    mix = ", ".join(f"{r} {k}" for r, k in card["joint"]["episodes_per_robot"].items())
    out.print(
        f"{len(card['goals'])} goals x {card['per_goal']} joint episodes ({mix}), mean "
        f"human length {card['mean_length']:.2f} steps, seed {card['seed']}, "
        f"{card['seconds']:.1f} s with {card['workers']} worker(s)"
    )
    return 0


def _splits(card: dict, out: str):
    """The card's train/val table: sequences, prefixes and file per split."""
    c = card["counts"]
    rows = [[k, c[k], c[f"{k}_prefixes"], card["files"][k]] for k in ("train", "val")]
    return table(f"dataset {out}", ["split", "sequences", "prefixes", "file"], rows)
