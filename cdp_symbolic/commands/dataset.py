"""``cdp dataset DOMAIN_DIR --per-goal N --seed S --out DIR``: predictor training data.

``--switch-prob p [--max-switches K]``: a sampled human who may change goal, with
the switch points and the exact switching-filter posteriors (docs/switching.md).
"""

from __future__ import annotations

import argparse

from cdp_symbolic.commands.output import console, print_json, progress_bar, table


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("domain_dir")
    p.add_argument("--per-goal", type=int, default=10_000,
                   help="uniform sequences per goal (paper: 10,000)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--format", choices=["jsonl", "parquet"], default="jsonl",
                   help="parquet needs pyarrow")
    p.add_argument("--workers", type=int, default=1, help="processes (the bytes do not depend "
                                                          "on it)")
    p.add_argument("--val-fraction", type=float, default=0.2)
    p.add_argument("--switch-prob", type=float, default=0.0,
                   help="before each step the human switches goal with this probability, to "
                        "a goal drawn uniformly from the other goals it can still complete; "
                        "posteriors use the switching filter with this hazard (default 0: "
                        "one goal, today's data)")
    p.add_argument("--max-switches", type=int, default=1,
                   help="at most this many switches per sequence (default 1; only with "
                        "--switch-prob)")
    p.add_argument("--specs")
    p.add_argument("--json", action="store_true", help="print the dataset card as JSON")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from cdp_symbolic.compiler.pipeline import load
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.learning.dataset import Format, build_dataset
    from cdp_symbolic.learning.predictor import domain_hash

    if not 0.0 < args.val_fraction < 1.0:
        raise CdpInputError(f"expected 0 < val fraction < 1, found {args.val_fraction}",
                            path="--val-fraction")
    dom = load(args.domain_dir, args.specs, max_ground_actions=args.max_ground_actions)
    with progress_bar() as progress:
        card = build_dataset(dom.bank, Path(args.out), per_goal=args.per_goal, seed=args.seed,
                             domain=dom.name, domain_hash=domain_hash(dom),
                             fmt=Format(args.format), workers=args.workers,
                             val_fraction=args.val_fraction, progress=progress,
                             switch_prob=args.switch_prob, max_switches=args.max_switches)
    if args.json:
        print_json(card)
        return 0
    c = card["counts"]
    out = console()
    out.print(table(f"dataset {args.out}", ["split", "sequences", "prefixes", "file"],
                    [["train", c["train"], c["train_prefixes"], card["files"]["train"]],
                     ["val", c["val"], c["val_prefixes"], card["files"]["val"]]]))
    out.print(f"{len(card['goals'])} goals x {card['per_goal']} sequences, mean length "
              f"{card['mean_length']:.2f} steps, seed {card['seed']}, {card['seconds']:.1f} s "
              f"with {card['workers']} worker(s)")
    if "switches" in card:
        sw = card["switches"]
        n = c["train"] + c["val"]
        out.print(f"switching human: p = {sw['switch_prob']:g} per step, at most "
                  f"{sw['max_switches']} switch(es); {sw['sequences_with_a_switch']} of {n} "
                  f"sequences switched ({sw['total']} switches); posteriors: switching filter "
                  f"with hazard {sw['hazard']:g}")
    return 0
