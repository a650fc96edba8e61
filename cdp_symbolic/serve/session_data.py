"""``cdp dataset --from-sessions DIR``: real human traces labelled by the exact filter.

Each finished collaborative episode of a ``cdp sessions export`` folder becomes one
record of ``cdp dataset --joint``'s schema (:data:`~cdp_symbolic.learning.joint.JOINT_SCHEMA`):
the person's steps, the whole joint episode's turns, and after each human step the
exact joint filter's belief (robot steps change the done-set, they are not evidence;
uniform prior, epsilon 0, as the simulated joint datasets). Records go to the
train/val split by the sequence hash of the human's steps, as every dataset does, in
the export's episode order; ``robot`` is the session's method, ``episode`` its index in
the export, and ``participant`` / ``session`` name where it came from.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from cdp_symbolic.artifacts import dumps, staged_dir
from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.serve.export import read_jsonl


def build_session_dataset(
    task: Any,
    bank: Any,
    folder: Path,
    out: Path,
    *,
    domain: str,
    domain_hash: str,
    val_fraction: float = 0.2,
) -> dict[str, Any]:
    """Write ``out/{train,val}.jsonl`` and ``out/dataset.json``; return the card."""
    from cdp_symbolic.learning.io import CARD, FORMAT_ID
    from cdp_symbolic.learning.joint import JOINT_SCHEMA, _with_extra, replay_posteriors
    from cdp_symbolic.learning.jsonl import DIGITS, JsonlRenderer
    from cdp_symbolic.learning.parts import sequence_hash, val_mask

    t0 = time.perf_counter()
    episodes = read_jsonl(Path(folder) / "episodes.jsonl")
    renderer = JsonlRenderer(bank.vocab.steps, bank.names)
    lines: dict[str, list[bytes]] = {"train": [], "val": []}
    counts = {"train": 0, "val": 0, "train_prefixes": 0, "val_prefixes": 0}
    per_goal: dict[str, dict[str, int]] = {}
    seen: dict[str, set[int]] = {}
    for k, ep in enumerate(episodes):
        goal = ep.get("goal")
        if goal not in bank.names:
            raise CdpInputError(
                f"episode {k + 1} names the goal {goal!r}, which this domain does not have",
                path=Path(folder) / "episodes.jsonl",
                line=k + 1,
            )
        turns = [(t["agent"], t["step"]) for t in ep["turns"]]
        try:
            steps, rows = replay_posteriors(task, bank, turns)
        except CdpInputError as err:
            raise CdpInputError(
                f"episode {k + 1} does not replay on this domain: {err.message}",
                path=Path(folder) / "episodes.jsonl",
                line=k + 1,
            ) from err
        if not steps:
            continue
        gi = bank.index(goal)
        seqs = np.array([[bank.vocab.index[s] for s in steps]], dtype=np.int64)
        lens = np.array([len(steps)], dtype=np.int64)
        line = renderer.render(gi, seqs, lens, rows[None, :, :]).split(b"\n")[0]
        h = sequence_hash(seqs, lens)
        split = "val" if bool(val_mask(h, val_fraction)[0]) else "train"
        extra = {
            "robot": ep["method"],
            "episode": k,
            "turns": [list(t) for t in turns],
            "participant": ep.get("participant"),
            "session": ep.get("session"),
        }
        lines[split].append(_with_extra(line, extra) + b"\n")
        counts[split] += 1
        counts[f"{split}_prefixes"] += len(steps)
        g = per_goal.setdefault(goal, {"train": 0, "val": 0, "distinct": 0, "duplicates": 0})
        g[split] += 1
        hashes = seen.setdefault(goal, set())
        if int(h[0]) in hashes:
            g["duplicates"] += 1
        else:
            hashes.add(int(h[0]))
            g["distinct"] += 1
    n = counts["train"] + counts["val"]
    if n == 0:
        raise CdpInputError(
            "expected at least one finished episode with a human step, found none",
            path=Path(folder) / "episodes.jsonl",
        )
    counts["per_goal"] = per_goal  # type: ignore[assignment]
    counts["distinct"] = sum(g["distinct"] for g in per_goal.values())
    counts["duplicates"] = sum(g["duplicates"] for g in per_goal.values())
    files = {"train": "train.jsonl", "val": "val.jsonl"}
    card = {
        "format": FORMAT_ID,
        "file_format": "jsonl",
        "domain": domain,
        "domain_hash": domain_hash,
        "seed": None,
        "per_goal": None,
        "val_fraction": val_fraction,
        "split": "by sequence hash of the human's steps (a sequence is never in both splits)",
        "files": files,
        "counts": counts,
        "mean_length": (counts["train_prefixes"] + counts["val_prefixes"]) / n,
        "goals": list(bank.names),
        "vocab": list(bank.vocab.steps),
        "schema": {
            **JOINT_SCHEMA,
            "robot": "string: the session's robot method",
            "episode": "int: the episode's index in the export's episodes.jsonl",
            "participant": "string: the participant's id",
            "session": "string: the session's id in the database",
        },
        "posterior_digits": DIGITS,
        "workers": 1,
        "sessions": {
            "source": str(Path(folder)),
            "episodes": n,
            "human": "real people (cdp serve), their steps as stored",
            "posteriors": "exact joint filter (Tracker, uniform prior, epsilon 0): robot "
            "steps change the done-set, not the belief",
        },
        "seconds": round(time.perf_counter() - t0, 3),
    }
    with staged_dir(Path(out)) as tmp:
        for split, name in files.items():
            (tmp / name).write_bytes(b"".join(lines[split]))
        (tmp / CARD).write_text(dumps(card), encoding="utf-8")
    return card
