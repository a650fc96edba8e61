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


def add_arguments(p: argparse.ArgumentParser) -> None:
    from cdp_symbolic.cli import _common, _with_defaults

    sub = p.add_subparsers(dest="format", required=True, parser_class=type(p), metavar="FORMAT")
    hddl = sub.add_parser("hddl", help="each goal as an HDDL domain + problem")
    gr = sub.add_parser("gr", help="the Ramirez-Geffner / Pereira goal-recognition format")
    for sp in (hddl, gr):
        sp.add_argument("domain_dir")
        sp.add_argument("--specs")
        sp.add_argument("--out", required=True, help="the output folder")
        sp.add_argument("--agent", default="human", help="the agent argument of every step")
    gr.add_argument(
        "--observed",
        default="10,30,50,70,100",
        help="observed percentages, comma-separated",
    )
    gr.add_argument(
        "--noisy",
        type=int,
        default=0,
        help="also write -noisy twins with K random extra observations (0: none)",
    )
    gr.add_argument("--per-goal", type=int, default=1, help="episodes per goal")
    gr.add_argument("--seed", type=int, default=0)
    for sp in (hddl, gr):
        _common(sp)
        _with_defaults(sp)


def run(args: argparse.Namespace) -> int:
    from cdp_symbolic.compiler.pipeline import load

    if args.format == "gr":
        observed = parse_observed(args.observed)
    dom = load(args.domain_dir, args.specs, max_ground_actions=args.max_ground_actions)
    if args.format == "hddl":
        files = hddl_files(dom, args.agent)
        what = f"{len(dom.goals)} goals as HDDL"
    else:
        from cdp_symbolic.export.gr import export_gr

        files = export_gr(
            dom,
            observed=observed,
            noisy=args.noisy,
            per_goal=args.per_goal,
            seed=args.seed,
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


def parse_observed(text: str) -> tuple[int, ...]:
    from cdp_symbolic.errors import CdpInputError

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
