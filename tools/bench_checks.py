"""Benchmark: the compile's executability check and distinctiveness pass, old against new.

    python tools/bench_checks.py [--domains kitchen,furniture] [--repeat 3]

Both implementations run in this one process, side by side on the same loaded domain:
the old ones are the references kept in ``tests/test_fast_checks.py``
(``reference_check_executable``, ``reference_distinctiveness``). Each timing is the best
of ``--repeat`` on a fresh policy bank (cold caches); ``identical`` says whether every
CheckResult (all goals, and the random generator's state after them) and every
distinctiveness field are equal. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from cdp_symbolic.compiler.pipeline import load
from cdp_symbolic.inference.distinct import distinctiveness
from cdp_symbolic.policies.bank import PolicyBank
from cdp_symbolic.policies.checks import check_executable

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from test_fast_checks import (  # noqa: E402
    distinct_fields,
    fields,
    reference_check_executable,
    reference_distinctiveness,
)

LIMIT, SAMPLES, DISTINCT_STATES = 200_000, 200, 500_000  # the compile's defaults


def best(run: Callable[[PolicyBank], Any], dom: Any, repeat: int) -> tuple[float, Any]:
    """The best wall time of ``run`` over ``repeat`` fresh banks, and its last result."""
    wall, out = float("inf"), None
    for _ in range(repeat):
        bank = PolicyBank(dom.goals, dom.bank.vocab)
        t0 = time.perf_counter()
        out = run(bank)
        wall = min(wall, time.perf_counter() - t0)
    return wall, out


def checks(dom: Any, check: Callable[..., Any]) -> Callable[[PolicyBank], Any]:
    def run(bank: PolicyBank) -> Any:
        rng = np.random.default_rng(0)  # one generator for all goals, as in the compile
        got = [fields(check(dom.task, g, LIMIT, SAMPLES, rng)) for g in bank.goals]
        return got, rng.bit_generator.state

    return run


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--domains", default="kitchen,furniture")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    out: dict[str, Any] = {}
    for name in args.domains.split(","):
        dom = load(ROOT / "domains" / name)
        old_c, ref_c = best(checks(dom, reference_check_executable), dom, args.repeat)
        new_c, got_c = best(checks(dom, check_executable), dom, args.repeat)

        def old_pass(bank: PolicyBank) -> Any:
            return distinct_fields(reference_distinctiveness(bank, max_states=DISTINCT_STATES))

        def new_pass(bank: PolicyBank) -> Any:
            return distinct_fields(distinctiveness(bank, max_states=DISTINCT_STATES))

        old_d, ref_d = best(old_pass, dom, args.repeat)
        new_d, got_d = best(new_pass, dom, args.repeat)
        out[name] = {
            "goals": len(dom.bank),
            "pairs": sum(r[3] for r in got_c[0]),
            "check_old_s": round(old_c, 4),
            "check_new_s": round(new_c, 4),
            "check_speedup": round(old_c / new_c, 1) if new_c else None,
            "check_identical": got_c == ref_c,
            "distinct_old_s": round(old_d, 4),
            "distinct_new_s": round(new_d, 4),
            "distinct_speedup": round(old_d / new_d, 1) if new_d else None,
            "distinct_identical": got_d == ref_d,
        }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
