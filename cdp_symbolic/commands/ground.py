"""``cdp ground DOMAIN_DIR``: parse + ground, print a summary."""

from __future__ import annotations

import argparse
import time
from collections import Counter

from cdp_symbolic.commands.output import console, print_json, table


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("domain_dir", help="folder with domain.pddl and problem.pddl or problems/")
    p.add_argument("--problem", help="problem file name or stem (default: the first)")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")


def run(args: argparse.Namespace) -> int:
    from cdp_symbolic.grounding import ground
    from cdp_symbolic.pddl import load_domain

    t0 = time.perf_counter()
    model = load_domain(args.domain_dir, args.problem)
    t1 = time.perf_counter()
    task = ground(model, args.max_ground_actions)
    t2 = time.perf_counter()
    by = Counter((a.schema, a.agent or "-") for a in task.actions)
    summary = {
        "domain": str(args.domain_dir),
        "problem": model.problem_path.name,
        "objects": len(task.objects),
        "atoms": len(task.atoms),
        "static_atoms": task.static_mask.bit_count(),
        "ground_actions": len(task.actions),
        "agents": list(task.agents),
        "applicable_in_init": len(task.applicable(task.init)),
        "by_schema": [{"schema": s, "agent": a, "actions": n} for (s, a), n in sorted(by.items())],
        "seconds": {"parse": round(t1 - t0, 4), "ground": round(t2 - t1, 4)},
    }
    if args.json:
        print_json(summary)
        return 0
    out = console()
    out.print(
        f"[bold]{args.domain_dir}[/bold] ({model.problem_path.name}): "
        f"{summary['objects']} objects, {summary['atoms']} atoms "
        f"({summary['static_atoms']} static), {summary['ground_actions']} ground actions, "
        f"agents: {', '.join(task.agents) or '-'}"
    )
    out.print(
        table(
            "ground actions by schema and agent",
            ["schema", "agent", "actions"],
            [[r["schema"], r["agent"], r["actions"]] for r in summary["by_schema"]],
        )
    )
    out.print(f"parse {t1 - t0:.3f} s, ground {t2 - t1:.3f} s")
    return 0
