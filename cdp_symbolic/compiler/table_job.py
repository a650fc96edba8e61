"""The compile's CDP-table stage, run in a worker process beside the checks.

The table (M(s, {}) over every reachable done-set), its ``cdp_table.json`` text and
the manifest's ``cdp`` summary need only the policy bank. The compile starts the
worker (:mod:`~cdp_symbolic.compiler.worker`) before the PDDL is parsed, so its
imports overlap the parse; once the bank exists it is pickled over (about 160 kB and
5 ms for the kitchen), and the worker sends back progress and then the finished
parts. The worker runs :func:`table_parts`, the function a caller may run in
process, so the bytes are the same either way (a test compares them).
"""

from __future__ import annotations

import contextlib
import json
import statistics
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from cdp_symbolic.artifacts import dumps
from cdp_symbolic.compiler.worker import Send, Worker, serve
from cdp_symbolic.inference.cdp import decisive_steps
from cdp_symbolic.inference.precompute import CdpTable, precompute
from cdp_symbolic.policies.bank import PolicyBank


@dataclass(frozen=True, slots=True)
class TableSpec:
    """What the table stage needs besides the bank (the compile's options)."""

    divergence: str
    theta: float | None
    limit: int
    seed: int
    samples: int
    top: int


@dataclass(frozen=True, slots=True)
class TableParts:
    """The stage's output: ``cdp_table.json``'s text and the manifest's ``cdp`` block."""

    json_text: str
    summary: dict[str, Any]


def table_parts(
    bank: PolicyBank, spec: TableSpec, progress: Callable[[int, int], None] | None = None
) -> TableParts:
    """Score the table, then render its file and summary (in this process)."""
    table = precompute(
        bank,
        spec.divergence,
        spec.theta,
        spec.limit,
        np.random.default_rng(spec.seed),  # its own generator, from the compile's seed
        spec.samples,
        progress,
    )
    return TableParts(table_json(table, bank), summary(table, bank, spec.top, spec.theta))


def summary(table: CdpTable, bank: PolicyBank, top: int, theta: float | None) -> dict[str, Any]:
    """The manifest's ``cdp`` block: theta, the M distribution and the ``top`` CDPs."""
    vals = sorted(table.scores.values())
    q = statistics.quantiles(vals, n=4) if len(vals) > 1 else [vals[0]] * 3
    hist_edges = [vals[0] + (vals[-1] - vals[0]) * k / 10 for k in range(11)]
    hist = [0] * 10
    for v in vals:
        k = min(9, int((v - vals[0]) / (vals[-1] - vals[0]) * 10)) if vals[-1] > vals[0] else 0
        hist[k] += 1
    everyone = list(range(len(bank)))
    best = []
    for done, m in sorted(table.cdps().items(), key=lambda t: (-t[1], t[0]))[:top]:
        best.append(
            {
                "done": bank.vocab.names(done),
                "M": round(m, 6),
                "decisive": [
                    {"step": d.step, "goals": list(d.goals)}
                    for d in decisive_steps(bank, done, everyone, limit=4)
                ],
            }
        )
    return {
        "divergence": table.divergence,
        "theta": table.theta,
        "theta_rule": "given" if theta is not None else "95th percentile of M(s,{})",
        "state_space": "exact"
        if table.exact
        else f"sampled ({table.samples_per_goal} linearizations per goal, all prefixes)",
        "states": len(vals),
        "num_cdps": len(table.cdps()),
        "M": {
            "min": vals[0],
            "q1": q[0],
            "median": q[1],
            "q3": q[2],
            "max": vals[-1],
            "mean": statistics.fmean(vals),
        },
        "histogram": {"edges": [round(e, 6) for e in hist_edges], "counts": hist},
        "top": best,
    }


def table_json(table: CdpTable, bank: PolicyBank) -> str:
    """``dumps`` of {divergence, theta, exact, states: [[names], M], ...}, built directly.

    The generic encoder with indentation is pure Python and takes seconds on 100,000
    rows; this writes the same bytes (a test compares them).
    """
    head = dumps(
        {"divergence": table.divergence, "theta": table.theta, "exact": table.exact, "states": []}
    )
    steps = [json.dumps(s, ensure_ascii=False) for s in bank.vocab.steps]
    rows = []
    for d, m in sorted(table.scores.items()):
        names = [steps[b] for b in _bits(d)]
        inner = ("[\n        " + ",\n        ".join(names) + "\n      ]") if names else "[]"
        rows.append(f"    [\n      {inner},\n      {float(round(m, 12))!r}\n    ]")
    if not rows:
        return head
    return head[: head.rindex("[]")] + "[\n" + ",\n".join(rows) + "\n  ]\n}\n"


def _bits(mask: int) -> list[int]:
    out = []
    while mask:
        low = mask & -mask
        out.append(low.bit_length() - 1)
        mask ^= low
    return out


# -- the worker process ---------------------------------------------------------------


class TableJob:
    """The table worker (:class:`~cdp_symbolic.compiler.worker.Worker`): start it early,
    :meth:`submit` the bank, then :meth:`result`."""

    def __init__(self, progress: Callable[[int, int], None] | None = None) -> None:
        self._worker = Worker("cdp_symbolic.compiler.table_job", "CDP-table", progress)

    def submit(self, bank: PolicyBank, spec: TableSpec) -> None:
        self._worker.submit((bank, spec))

    def result(self) -> TableParts:
        return self._worker.take()[1]  # type: ignore[no-any-return]

    def cancel(self) -> None:
        self._worker.cancel()

    @property
    def returncode(self) -> int | None:
        return self._worker.returncode


def _handle(
    request: tuple[PolicyBank, TableSpec], send: Send, _cleanup: contextlib.ExitStack
) -> None:
    bank, spec = request
    send(b"r", table_parts(bank, spec, lambda k, n: send(b"p", (k, n))))


if __name__ == "__main__":  # run as -m: pickle the classes under their module's name
    from cdp_symbolic.compiler import table_job

    serve(table_job._handle)
