"""``cdp export {hddl,gr} DOMAIN_DIR --out DIR``: the domain in other communities' formats.

- ``hddl``: each goal as an HDDL domain + problem (``<out>/<goal>/domain.hddl``,
  ``problem.hddl``), written by unified-planning from ``model.htn``
  (:mod:`cdp_symbolic.export.hddl`);
- ``gr``: the Ramirez-Geffner / Pereira goal-recognition benchmark format from
  simulated solo human episodes (:mod:`cdp_symbolic.export.gr`).

Both write one marked output folder, atomically (``cdp_symbolic.artifacts``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

GR_ONLY = ("observed", "noisy", "per_goal", "seed")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("format", choices=("hddl", "gr"), help="hddl or gr")
    p.add_argument("domain_dir")
    p.add_argument("--specs")
    p.add_argument("--out", required=True, help="the output folder")
    p.add_argument(
        "--agent", default="human", help="the agent argument of every step (default: human)"
    )
    p.add_argument(
        "--observed",
        help="gr: observed percentages, comma-separated (default: 10,30,50,70,100)",
    )
    p.add_argument(
        "--noisy",
        type=int,
        help="gr: also write -noisy twins with K random extra observations (default: 0, none)",
    )
    p.add_argument("--per-goal", type=int, help="gr: episodes per goal (default: 1)")
    p.add_argument("--seed", type=int, help="gr: random seed (default: 0)")


def run(args: argparse.Namespace) -> int:
    from cdp_symbolic.compiler.pipeline import load
    from cdp_symbolic.errors import CdpInputError

    if args.format == "hddl":
        for dest in GR_ONLY:
            if getattr(args, dest) is not None:
                flag = "--" + dest.replace("_", "-")
                raise CdpInputError(f"{flag} is an option of `export gr`, not of hddl", path=flag)
    else:
        observed = parse_observed(args.observed)
        noisy = 0 if args.noisy is None else args.noisy
        if noisy < 0 or noisy > 1000:
            raise CdpInputError(f"expected a count in [0, 1000], found {noisy}", path="--noisy")
    dom = load(args.domain_dir, args.specs, max_ground_actions=args.max_ground_actions)
    if args.format == "hddl":
        files = hddl_files(dom, args.agent)
        what = f"{len(dom.goals)} goals as HDDL"
    else:
        from cdp_symbolic.export.gr import export_gr

        files = export_gr(
            dom,
            observed=observed,
            noisy=noisy,
            per_goal=1 if args.per_goal is None else args.per_goal,
            seed=0 if args.seed is None else args.seed,
            agent=args.agent,
        )
        problems = sum(1 for n in files if n.endswith(".tar.bz2"))
        what = f"{problems} goal-recognition problems"
    from cdp_symbolic.artifacts import write_dir_atomic

    write_dir_atomic(Path(args.out), files)
    print(f"wrote {what} to {args.out}")
    return 0


def hddl_files(dom, agent: str) -> dict[str, str | bytes]:
    from cdp_symbolic.artifacts import dumps
    from cdp_symbolic.export.hddl import MAX_BLOCK_ORDERS, export_goals

    goals = export_goals(dom, agent)
    files: dict[str, str | bytes] = {}
    index = []
    for g in goals:
        files[f"{g.slug}/domain.hddl"] = g.domain_text
        files[f"{g.slug}/problem.hddl"] = g.problem_text
        index.append(
            {
                "goal": g.goal,
                "domain": f"{g.slug}/domain.hddl",
                "problem": f"{g.slug}/problem.hddl",
                "tasks": len(g.problem.tasks),
                "methods": len(g.problem.methods),
            }
        )
    files["export.json"] = dumps(
        {
            "format": "hddl",
            "domain": dom.name,
            "agent": agent,
            "max_block_orders": MAX_BLOCK_ORDERS,
            "goals": index,
        }
    )
    return files


def parse_observed(text: str | None) -> tuple[int, ...]:
    from cdp_symbolic.errors import CdpInputError

    if text is None:
        return (10, 30, 50, 70, 100)
    out = []
    for part in text.split(","):
        part = part.strip()
        if not part.isdigit() or not 1 <= int(part) <= 100:
            raise CdpInputError(
                f"expected percentages in 1..100, comma-separated, found {part!r}",
                path="--observed",
            )
        out.append(int(part))
    if len(set(out)) != len(out):
        raise CdpInputError("a percentage is given twice", path="--observed")
    return tuple(sorted(out))
