"""``cdp compile`` / ``cdp-compile DOMAIN_DIR``: checks, banks and CDP tables."""

from __future__ import annotations

import argparse
import sys

from cdp_symbolic.commands.output import console, print_json, progress_bar, sci, table


def add_arguments(p: argparse.ArgumentParser) -> None:
    from cdp_symbolic.inference.divergence import DIVERGENCES
    from cdp_symbolic.policies.deadends import DEAD_END_LIMIT

    p.add_argument("domain_dir", help="domains/<name> (its specs: htn_specs/<name> beside it)")
    p.add_argument("--out", help="artifact folder (default: build/<name> beside domains/)")
    p.add_argument("--specs", help="spec file or folder (overrides htn_specs/<name>)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--samples",
        type=int,
        default=200,
        help="samples for the sampled checks and the sampled CDP space",
    )
    p.add_argument(
        "--check-limit",
        type=int,
        default=200_000,
        help="(done-set, state) pairs below which executability is checked exactly",
    )
    p.add_argument(
        "--cdp-limit",
        type=int,
        default=150_000,
        help="done-sets below which M(s,{}) is computed over the whole space",
    )
    p.add_argument(
        "--divergence",
        choices=sorted(DIVERGENCES),
        default=None,
        help="default: tv (hide-and-seek maps: the spec's own, e.g. disjoint)",
    )
    p.add_argument(
        "--theta", type=float, help="CDP threshold (default: the 95th percentile of M(s,{}))"
    )
    p.add_argument("--no-fd", action="store_true", help="skip the Fast Downward reachability")
    p.add_argument(
        "--allow-unproved",
        action="store_true",
        help=f"accept a goal whose dead-end search passes its bound ({DEAD_END_LIMIT:,} "
        "positions) on sampled histories (its check line then says 'unproved: sampled N')",
    )
    p.add_argument("--json", action="store_true", help="print the manifest as JSON")


def run(args: argparse.Namespace) -> int:
    from cdp_symbolic.scenarios.registry import detect

    return detect(args.domain_dir).compile(args)


def compile_cooking(args: argparse.Namespace) -> int:
    """A cooking domain folder: checks, policy banks and the CDP table."""
    from cdp_symbolic.compiler.compile import Options, compile_domain

    opts = Options(
        seed=args.seed,
        samples=args.samples,
        check_limit=args.check_limit,
        cdp_limit=args.cdp_limit,
        divergence=args.divergence or "tv",
        theta=args.theta,
        fd=not args.no_fd,
        allow_unproved=args.allow_unproved,
    )
    with progress_bar() as prog:
        rep = compile_domain(
            args.domain_dir,
            args.out,
            args.specs,
            opts,
            prog,
            max_ground_actions=args.max_ground_actions,
        )
    m = rep.manifest
    for warning in rep.warnings:
        print(warning, file=sys.stderr)
    if args.json:
        print_json(m)
    else:
        out = console()
        rows = [
            [
                g["name"],
                g["num_steps"],
                sci(int(g["num_policies"])),
                f"{g['mean_length']:.2f}",
                g["executable"],
            ]
            for g in m["goals"]
        ]
        out.print(
            table(
                f"{m['domain']}: {len(rows)} goals",
                ["goal", "steps", "|P_g|", "mean length", "executable"],
                rows,
            )
        )
        out.print(f"mean ground-truth length over the goals: {m['mean_length']:.2f} steps")
        out.print("checks: " + ", ".join(f"{k} {v}" for k, v in m["checks"].items()))
        c = m["cdp"]
        out.print(
            f"CDPs ({c['divergence']}, theta={c['theta']:g}, {c['state_space']}, "
            f"{c['states']} states): {c['num_cdps']} CDPs; M min {c['M']['min']:.3g}, "
            f"median {c['M']['median']:.3g}, max {c['M']['max']:.3g}"
        )
        for t in c["top"][:5]:
            dec = "; ".join(
                f"{d['step']} -> {', '.join(d['goals'][:3])}{'...' if len(d['goals']) > 3 else ''}"
                for d in t["decisive"][:3]
            )
            done = t["done"]
            shown = ", ".join(done[:4]) + (f", ... ({len(done)} steps)" if len(done) > 4 else "")
            out.print(f"  M={t['M']:.3g} after {{{shown or 'nothing'}}}: {dec}")
        d = m.get("distinctiveness", {})
        if "wcd_max" in d:
            pairs = "; ".join(f"{' / '.join(p['goals'])} {p['wcd']}" for p in d["most_ambiguous"])
            out.print(
                f"goal ambiguity: wcd_max {d['wcd_max']} (longest shared prefix); most "
                f"ambiguous pairs: {pairs} (cdp diagnose for more)"
            )
        elif d:
            out.print(f"goal ambiguity: {d['skipped']}")
        total = sum(m["timings"].values())
        out.print(
            f"time {total:.2f} s; artifacts "
            f"{'written to' if rep.written else 'unchanged in'} {rep.out}"
        )
    return 0
