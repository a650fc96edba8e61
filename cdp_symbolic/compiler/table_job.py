"""The compile's CDP-table stage, run in a worker process beside the checks.

The table (M(s, {}) over every reachable done-set), its ``cdp_table.json`` text and
the manifest's ``cdp`` summary need only the policy bank. :func:`start` launches
``python -m cdp_symbolic.compiler.table_job`` *before* the PDDL is parsed, so the
worker's imports overlap the parse; once the bank exists it is pickled to the
worker's stdin (about 160 kB and 5 ms for the kitchen), and the worker sends back
progress and then the finished parts on its stdout. The worker runs the same
functions as :func:`table_parts` does in process, so the bytes are the same either
way (a test compares them). The checks, which are pure Python, keep the main
process's core; the table takes the other one, where a thread would share the GIL.

Frames on the worker's stdout: one kind byte, an 8-byte big-endian length, a pickle.
``p`` is progress ``(done, total)``, ``r`` the :class:`TableParts`, ``e`` a
:class:`~cdp_symbolic.errors.CdpInputError` or the text of any other traceback.
"""

from __future__ import annotations

import json
import pickle
import statistics
import struct
import subprocess
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import IO, Any

import numpy as np

from cdp_symbolic.artifacts import dumps
from cdp_symbolic.errors import CdpError, CdpInputError
from cdp_symbolic.inference.cdp import decisive_steps
from cdp_symbolic.inference.precompute import CdpTable, precompute
from cdp_symbolic.policies.bank import PolicyBank

_HEAD = struct.Struct(">cQ")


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
    """A running table worker: :meth:`submit` the bank, then :meth:`result`."""

    def __init__(self, progress: Callable[[int, int], None] | None = None) -> None:
        self._progress = progress
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "cdp_symbolic.compiler.table_job"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        self._reply: tuple[bytes, Any] | None = None
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def submit(self, bank: PolicyBank, spec: TableSpec) -> None:
        assert self._proc.stdin is not None
        try:
            self._proc.stdin.write(pickle.dumps((bank, spec), pickle.HIGHEST_PROTOCOL))
            self._proc.stdin.close()
        except BrokenPipeError:  # the worker died at start; result() says why
            pass

    def _read(self) -> None:
        out = self._proc.stdout
        assert out is not None
        try:
            while (frame := _read_frame(out)) is not None:
                kind, payload = frame
                if kind != b"p":
                    self._reply = frame
                    return
                if self._progress is not None:
                    self._progress(*payload)
        except Exception:  # noqa: BLE001 - a broken frame; result() reports the worker
            import traceback

            self._reply = (b"e", traceback.format_exc())

    def result(self) -> TableParts:
        self._reader.join()
        err = self._proc.stderr.read().decode(errors="replace") if self._proc.stderr else ""
        code = self._proc.wait()
        if self._reply is None:
            last = err.strip().splitlines()[-1:] or ["no output"]
            raise CdpError(f"the CDP-table worker stopped (exit code {code}): {last[0]}")
        kind, payload = self._reply
        if kind == b"e":
            if isinstance(payload, CdpInputError):
                raise payload
            raise CdpError(f"the CDP-table worker failed:\n{payload}")
        return payload  # type: ignore[no-any-return]

    def cancel(self) -> None:
        """Stop the worker (a failed check elsewhere); safe to call after it ended."""
        if self._proc.poll() is None:
            self._proc.kill()
        self._proc.wait()
        self._reader.join()
        for stream in (self._proc.stdin, self._proc.stdout, self._proc.stderr):
            if stream is not None and not stream.closed:
                stream.close()

    def close(self) -> None:
        for stream in (self._proc.stdout, self._proc.stderr):
            if stream is not None:
                stream.close()


def _read_frame(stream: IO[bytes]) -> tuple[bytes, Any] | None:
    head = stream.read(_HEAD.size)
    if len(head) < _HEAD.size:
        return None
    kind, size = _HEAD.unpack(head)
    body = stream.read(size)
    if len(body) < size:
        return None
    return kind, pickle.loads(body)


def _write_frame(stream: IO[bytes], kind: bytes, payload: object) -> None:
    body = pickle.dumps(payload, pickle.HIGHEST_PROTOCOL)
    stream.write(_HEAD.pack(kind, len(body)) + body)
    stream.flush()


def _worker() -> None:
    import traceback

    out = sys.stdout.buffer
    data = sys.stdin.buffer.read()
    if not data:  # the compile stopped before it had a bank
        return
    bank, spec = pickle.loads(data)
    try:
        parts = table_parts(bank, spec, lambda k, n: _write_frame(out, b"p", (k, n)))
    except CdpInputError as err:
        _write_frame(out, b"e", err)  # it pickles whole (CdpInputError.__reduce__)
    except Exception:  # noqa: BLE001 - reported to the compile, which raises it
        _write_frame(out, b"e", traceback.format_exc())
    else:
        _write_frame(out, b"r", parts)


if __name__ == "__main__":  # run as -m: pickle the classes under their module's name
    from cdp_symbolic.compiler.table_job import _worker as worker

    worker()
