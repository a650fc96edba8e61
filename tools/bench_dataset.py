#!/usr/bin/env python3
"""Time ``cdp dataset`` on a domain and print one JSON object.

Usage::

    python tools/bench_dataset.py                         # kitchen, 10,000 per goal
    python tools/bench_dataset.py --per-goal 1000 --workers 1
    python tools/bench_dataset.py --domain domains/furniture --keep /tmp/furniture_data

The output folder is a temporary one (removed afterwards) unless ``--keep`` names
one. The JSON holds the sequence and prefix counts, the wall time of the build
(without loading the domain), the time to load the domain, the bytes written and
the sequences per second.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cdp_symbolic.compiler.pipeline import load  # noqa: E402
from cdp_symbolic.learning import Format, build_dataset, domain_hash  # noqa: E402


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--domain", default=str(ROOT / "domains" / "kitchen"))
    p.add_argument("--per-goal", type=int, default=10_000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--format", choices=["jsonl", "parquet"], default="jsonl")
    p.add_argument("--keep", help="write the dataset here and keep it")
    args = p.parse_args()

    t0 = time.perf_counter()
    dom = load(args.domain)
    load_s = time.perf_counter() - t0
    out = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="cdp-bench-"))
    try:
        t1 = time.perf_counter()
        card = build_dataset(
            dom.bank,
            out,
            per_goal=args.per_goal,
            seed=args.seed,
            domain=dom.name,
            domain_hash=domain_hash(dom),
            fmt=Format(args.format),
            workers=args.workers,
        )
        seconds = time.perf_counter() - t1
        size = sum(f.stat().st_size for f in out.iterdir() if f.is_file())
    finally:
        if not args.keep:
            shutil.rmtree(out, ignore_errors=True)
    n = card["counts"]["train"] + card["counts"]["val"]
    print(
        json.dumps(
            {
                "domain": dom.name,
                "goals": len(dom.bank),
                "per_goal": args.per_goal,
                "sequences": n,
                "prefixes": card["counts"]["train_prefixes"] + card["counts"]["val_prefixes"],
                "workers": args.workers,
                "format": args.format,
                "seconds": round(seconds, 2),
                "load_domain_seconds": round(load_s, 2),
                "sequences_per_second": round(n / seconds),
                "bytes": size,
                "out": str(out) if args.keep else None,
            }
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
