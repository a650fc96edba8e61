"""``cdp sample DOMAIN_DIR --goal NAME -n N --seed S --json``: uniform linearizations."""

from __future__ import annotations

import argparse

from cdp_symbolic.commands.output import console, print_json


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("domain_dir")
    p.add_argument("--goal", required=True, help="goal name, as in the specs")
    p.add_argument("-n", type=int, default=5, help="how many sequences")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--specs")
    p.add_argument("--json", action="store_true")


def run(args: argparse.Namespace) -> int:
    from cdp_symbolic.compiler.pipeline import load, rng_for
    from cdp_symbolic.errors import CdpInputError, suggest
    from cdp_symbolic.policies.sampling import sample_steps

    dom = load(args.domain_dir, args.specs, max_ground_actions=args.max_ground_actions)
    if args.goal not in dom.bank.names:
        raise CdpInputError(
            f"unknown goal {args.goal!r}", path="--goal", hint=suggest(args.goal, dom.bank.names)
        )
    if args.n < 0:
        raise CdpInputError(f"expected -n >= 0, found {args.n}", path="-n")
    seqs = sample_steps(dom.bank[args.goal], rng_for(args.seed), args.n)
    if args.json:
        print_json({"goal": args.goal, "sequences": seqs})
    else:
        out = console()
        for k, s in enumerate(seqs, 1):
            out.print(f"{k:>3}. " + " ".join(s))
    return 0
