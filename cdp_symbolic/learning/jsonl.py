"""Fast JSONL rendering of dataset records (``cdp dataset``'s bottleneck otherwise).

A record is ``{"goal": ..., "steps": [...], "posteriors": [[...], ...]}``; with ~19
prefixes x 30 goals per record, formatting numbers one by one in Python would cost
more than sampling and the exact posteriors together.
"""

from __future__ import annotations

import json

import numpy as np

DIGITS = 8  # significant digits of the stored posteriors (computed in float64)


class JsonlRenderer:
    """Renders records to bytes with numpy: each record is a row of *pieces* (ids into a
    table of byte strings: separators, step names, formatted probabilities; the empty
    piece pads short sequences), and the bytes are gathered in one pass."""

    _FIXED = ["", ", ", ",", "], [", '], "posteriors": [[', "]]}\n"]
    EMPTY, COMMA_SP, COMMA, ROW_SEP, MID, END = range(6)

    def __init__(self, vocab: tuple[str, ...], goals: tuple[str, ...]) -> None:
        heads = ['{"goal": ' + json.dumps(g, ensure_ascii=False) + ', "steps": [' for g in goals]
        steps = [json.dumps(s, ensure_ascii=False) for s in vocab]
        self.head0 = len(self._FIXED)
        self.step0 = self.head0 + len(heads)
        self.table = [p.encode() for p in self._FIXED + heads + steps]

    def render(self, goal: int, seqs: np.ndarray, lengths: np.ndarray, post: np.ndarray) -> bytes:
        """The JSONL bytes of ``len(seqs)`` records of goal index ``goal``."""
        b, t, g = post.shape
        if b == 0:
            return b""
        live = np.arange(t) < lengths[:, None]  # (B, T)
        last = np.arange(t) == (lengths - 1)[:, None]
        # A cell piece is a probability and what follows it: "," inside a row, "], ["
        # after a row's last cell, nothing after the last row. Each distinct nonzero
        # probability is formatted once.
        nz = live[..., None] & (post > 0.0)
        vals, inverse = np.unique(post[nz], return_inverse=True)
        fmt = f"{{:.{DIGITS}g}}".format
        texts = [b"0"] + [fmt(v).encode() for v in vals.tolist()]
        base = len(self.table)
        table = self.table + [x + sep for x in texts for sep in (b",", b"], [", b"")]
        value = np.zeros((b, t, g), dtype=np.int64)
        value[nz] = inverse + 1
        kind = np.zeros((b, t, g), dtype=np.int64)
        kind[:, :, -1] = np.where(last, 2, 1)
        rows = np.where(live[..., None], base + 3 * value + kind, self.EMPTY).reshape(b, -1)
        steps = np.where(live, seqs + self.step0, self.EMPTY)
        step_sep = np.where(live & ~last, self.COMMA_SP, self.EMPTY)
        ids = np.concatenate(
            [
                np.full((b, 1), self.head0 + goal),
                np.stack([steps, step_sep], axis=2).reshape(b, -1),
                np.full((b, 1), self.MID),
                rows,
                np.full((b, 1), self.END),
            ],
            axis=1,
        ).ravel()
        return _gather(table, ids)


def _gather(table: list[bytes], ids: np.ndarray) -> bytes:
    """b"".join(table[i] for i in ids), vectorised."""
    lens = np.fromiter((len(p) for p in table), np.int64, len(table))
    starts = np.concatenate([[0], np.cumsum(lens)[:-1]])
    buf = np.frombuffer(b"".join(table), dtype=np.uint8)
    n = lens[ids]
    ends = np.cumsum(n)
    src = np.repeat(starts[ids] - (ends - n), n) + np.arange(int(ends[-1]) if len(ends) else 0)
    return buf[src].tobytes()
