"""The per-goal parts a dataset is built from, and how they are split and joined.

A part is one goal's train/val files; the split is a group split by a hash of each
sequence (a sequence is never in both splits); parts are built here or over worker
processes and concatenated in goal order, so the bytes do not depend on the workers.
Shared by the solo (``dataset.py``) and joint (``joint.py``) datasets.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from enum import Enum
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from cdp_symbolic.policies.bank import PolicyBank

Progress = Callable[[str, int, int], None]


class Format(Enum):
    JSONL = "jsonl"
    PARQUET = "parquet"


@dataclass(frozen=True, slots=True)
class GoalPart:
    """What one goal contributed: its part files and counts."""

    goal: int
    train_path: Path
    val_path: Path
    n_train: int
    n_val: int
    steps_train: int
    steps_val: int
    distinct: int = 0
    switched: int = 0  # sequences with at least one switch
    switches: int = 0  # switches in all


_MULT = np.uint64(0x9E3779B97F4A7C15)


def sequence_hash(seqs: np.ndarray, lens: np.ndarray) -> np.ndarray:
    """A 64-bit hash per row of the first ``lens[r]`` step indices (splitmix64-mixed)."""
    h = np.full(len(seqs), np.uint64(0xCBF29CE484222325))
    cols = np.arange(seqs.shape[1])
    for k in cols:
        live = k < lens
        x = seqs[:, k].astype(np.uint64) + np.uint64(1)
        h = np.where(live, (h ^ x) * _MULT, h)
    h ^= lens.astype(np.uint64) * np.uint64(0xBF58476D1CE4E5B9)
    h ^= h >> np.uint64(30)
    h *= np.uint64(0xBF58476D1CE4E5B9)
    h ^= h >> np.uint64(27)
    h *= np.uint64(0x94D049BB133111EB)
    h ^= h >> np.uint64(31)
    return h


def val_mask(hashes: np.ndarray, val_fraction: float) -> np.ndarray:
    """True for the sequences of the val split: a pure function of the sequence."""
    return (hashes >> np.uint64(11)).astype(np.float64) * 2.0**-53 < val_fraction


def mp_context():
    """fork where there is one (no re-import of ``__main__``, fast start), else spawn."""
    import multiprocessing

    methods = multiprocessing.get_all_start_methods()
    return get_context("fork" if "fork" in methods else "spawn")


def build_parts(
    run: Callable[[tuple], GoalPart],
    jobs: list[tuple],
    workers: int,
    progress: Progress | None,
    stage: str,
) -> list[GoalPart]:
    """Every goal's part, in goal order, here or over ``workers`` processes (``run`` is a
    module-level function, so it pickles); the bytes do not depend on ``workers``."""
    n = len(jobs)
    parts: list[GoalPart] = []
    if workers == 1 or n == 1:
        for gi, job in enumerate(jobs):
            parts.append(run(job))
            if progress:
                progress(stage, gi + 1, n)
        return parts
    with ProcessPoolExecutor(min(workers, n), mp_context=mp_context()) as pool:
        for gi, part in enumerate(pool.map(run, jobs)):
            parts.append(part)
            if progress:
                progress(stage, gi + 1, n)
    return parts


def part_counts(bank: PolicyBank, parts: list[GoalPart], per_goal: int) -> dict:
    """The card's ``counts``: sequences and prefixes per split, distinct and duplicates."""
    return {
        "train": sum(p.n_train for p in parts),
        "val": sum(p.n_val for p in parts),
        "train_prefixes": sum(p.steps_train for p in parts),
        "val_prefixes": sum(p.steps_val for p in parts),
        "per_goal": {
            bank.names[p.goal]: {
                "train": p.n_train,
                "val": p.n_val,
                "distinct": p.distinct,
                "duplicates": per_goal - p.distinct,
            }
            for p in parts
        },
        "distinct": sum(p.distinct for p in parts),
        "duplicates": sum(per_goal - p.distinct for p in parts),
    }


def concatenate(paths: list[Path], dest: Path, fmt: Format) -> None:
    if fmt is Format.PARQUET:
        from cdp_symbolic.learning.io import concat_parquet

        concat_parquet(paths, dest)
        return
    with open(dest, "wb") as out:
        for p in paths:
            with open(p, "rb") as src:
                shutil.copyfileobj(src, out, 1 << 22)
