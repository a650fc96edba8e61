"""``cdp gr-score DIR``: the toolkit's exact recogniser on a ``cdp export gr`` folder.

Prints top-1 and in-set accuracy by observed % (and noisy or not), so that another
goal recogniser run on the same archives can be compared with it. The domain and
specs are the ones ``export.json`` names, unless ``--domain`` / ``--specs`` say
otherwise. The method (``cdp_symbolic.export.gr_score``): the exact posterior over the
hypotheses given the observed subsequence, from counted linearizations.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    from cdp_symbolic.export.gr_score import MAX_STATES

    p.add_argument("dir", help="a folder written by `cdp export gr`")
    p.add_argument("--domain", help="the domain folder (default: the one export.json names)")
    p.add_argument("--specs", help="the specs (default: the ones export.json names)")
    p.add_argument(
        "--max-states",
        type=int,
        default=MAX_STATES,
        help="done-sets the exact count may visit per (goal, observations) before it "
        f"falls back to sampling (default: {MAX_STATES:,})",
    )
    p.add_argument("--json", action="store_true")


def run(args: argparse.Namespace) -> int:
    from cdp_symbolic.commands.output import print_json
    from cdp_symbolic.compiler.pipeline import load
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.export.gr_score import score
    from cdp_symbolic.grounding.ground import DEFAULT_MAX_GROUND_ACTIONS

    folder = Path(args.dir)
    meta_path = folder / "export.json"
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise CdpInputError(
            f"expected a folder written by `cdp export gr` (its export.json), found: {err}",
            path=str(meta_path),
        ) from err
    if not isinstance(meta, dict) or meta.get("format") != "gr":
        raise CdpInputError("expected export.json of format gr", path=str(meta_path))
    if args.max_states < 1:
        raise CdpInputError(f"expected a count >= 1, found {args.max_states}", path="--max-states")
    dom = load(
        args.domain or meta["domain_dir"],
        args.specs or (None if args.domain else meta.get("specs")),
        max_ground_actions=DEFAULT_MAX_GROUND_ACTIONS,
    )
    data = score(folder, dom, meta["hypotheses"], args.max_states, int(meta.get("noisy", 0)))
    if args.json:
        print_json(data)
        return 0
    print(f"{data['domain']}: {data['archives']} problems, recogniser: {data['method']} belief")
    print(
        f"{'observed':>8} {'noisy':>5} {'problems':>8} {'top-1':>7} {'in-set':>7} "
        f"{'spread':>6} {'P(real)':>7} {'unexpl.':>7}"
    )
    for r in data["rows"]:
        print(
            f"{r['observed']:>7}% {'yes' if r['noisy'] else 'no':>5} {r['problems']:>8} "
            f"{r['top1']:>7.3f} {r['in_set']:>7.3f} {r['spread']:>6.2f} {r['p_real']:>7.3f} "
            f"{r['unexplained']:>7}"
        )
    return 0
