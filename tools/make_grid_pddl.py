#!/usr/bin/env python3
"""ASCII hide-and-seek map -> PDDL problem (+ a copy of the domain) in the map's folder.

    python tools/make_grid_pddl.py domains/hide_and_seek/*/map.txt
    python tools/make_grid_pddl.py --check domains/hide_and_seek/*/map.txt   # exit 1 if stale

Each map folder becomes a self-contained domain dir: ``domain.pddl`` (copied from
``--domain``, default ``domains/hide_and_seek/domain.pddl``) and ``problem.pddl``.
Output is deterministic; files are written via a temp file and an atomic rename.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cdp_symbolic.errors import CdpInputError  # noqa: E402
from cdp_symbolic.scenarios.hide_seek.mapfile import load_map  # noqa: E402
from cdp_symbolic.scenarios.hide_seek.pddl_export import problem_pddl  # noqa: E402


def write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("maps", nargs="+", type=Path, help="map.txt files (or their folders)")
    parser.add_argument("--domain", type=Path, default=ROOT / "domains/hide_and_seek/domain.pddl")
    parser.add_argument("--check", action="store_true", help="only report stale files")
    args = parser.parse_args(argv)
    domain_text = args.domain.read_text(encoding="utf-8")
    stale = 0
    for arg in args.maps:
        folder = arg if arg.is_dir() else arg.parent
        try:
            grid = load_map(arg)
        except CdpInputError as err:
            print(err, file=sys.stderr)
            return 2
        for name, text in (("domain.pddl", domain_text), ("problem.pddl", problem_pddl(grid))):
            target = folder / name
            old = target.read_text(encoding="utf-8") if target.exists() else None
            if old == text:
                continue
            if args.check:
                print(f"{target}: stale", file=sys.stderr)
                stale += 1
            else:
                write_atomic(target, text)
                print(f"wrote {target}")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
