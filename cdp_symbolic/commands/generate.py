"""``cdp generate FAMILY.yaml --out DIR``: a family of synthetic task domains.

Writes ``DIR/domains/<name>/`` (``domain.pddl``, ``problem.pddl``, ``params.json``)
and ``DIR/htn_specs/<name>/goals.yaml`` for every domain of the family, plus
``DIR/family.json`` (the family's seed, mode and every domain's parameters), as one
marked output folder written atomically (``cdp_symbolic/artifacts.py``). The same
family file gives the same bytes. Format and structures: ``docs/generate.md``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("study", metavar="FAMILY.yaml", help="the family file (docs/generate.md)")
    p.add_argument("--out", required=True, help="the folder to write (domains/, htn_specs/)")
    p.add_argument("--json", action="store_true", help="print family.json instead of a table")


def run(args: argparse.Namespace) -> int:
    from cdp_symbolic.artifacts import write_dir_atomic
    from cdp_symbolic.generate import generate, load_family

    family = load_family(args.study)
    domains = generate(family)
    index = {
        "family": family.name,
        "seed": family.seed,
        "mode": family.mode,
        "count": family.count,
        "description": family.description,
        "domains": [{"name": d.name, **d.params} for d in domains],
    }
    files: dict[str, str] = {"family.json": json.dumps(index, indent=2) + "\n"}
    for d in domains:
        files[f"domains/{d.name}/domain.pddl"] = d.domain_pddl
        files[f"domains/{d.name}/problem.pddl"] = d.problem_pddl
        files[f"domains/{d.name}/params.json"] = d.params_json()
        files[f"htn_specs/{d.name}/goals.yaml"] = d.spec_yaml
    write_dir_atomic(Path(args.out), files)
    if args.json:
        print(files["family.json"], end="")
        return 0
    keys = list(domains[0].params)
    print(f"{family.name}: {len(domains)} domains ({family.mode}, seed {family.seed})")
    print("  " + "name".ljust(24) + " ".join(k.rjust(10) for k in keys))
    for d in domains:
        print("  " + d.name.ljust(24) + " ".join(str(d.params[k]).rjust(10) for k in keys))
    print(f"written to {args.out} (domains/<name>, htn_specs/<name>)")
    return 0
