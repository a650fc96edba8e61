"""Training sequences for goal predictors (Sec. 4.3.1): ``cdp dataset``.

Per goal, ``per_goal`` exactly uniform linearizations (the paper: 10,000 per recipe)
with the exact Bayes posterior after every prefix as soft labels. The 80/20 split is a
group split by sequence: a sequence goes to val when a hash of its steps falls below
``val_fraction``, so a sequence drawn twice (small goals repeat: Plain Parfait has 720
linearizations) is never in both splits, and each split's share is ``val_fraction`` in
expectation. Goal ``i`` draws from its own stream
``SeedSequence([seed, i])``, so the bytes do not depend on how many workers run: the
goals are split among them and the parts concatenated in goal order.

Records are streamed in chunks to part files inside a staged output folder
(:func:`cdp_symbolic.artifacts.staged_dir`) that replaces ``out`` only when complete:
an interrupted run leaves what was there before. Memory stays flat as ``per_goal``
grows (one 8-byte hash per draw is kept to count distinct sequences).

With ``switch_prob`` p > 0 (docs/switching.md) goal ``i``'s sequences are those of a
human who *starts* on goal i and may change their mind
(:func:`cdp_symbolic.learning.sampler.sample_switching`, at most ``max_switches``
times); a record's ``goal`` is then the goal pursued at the end (the one the sequence
completes), ``start_goal`` the first, ``switches`` the list of ``[step_index,
new_goal]``, and ``posteriors`` the exact switching filter with hazard ``h = p``
(SPEC §11). That filter allows any number of switches to any goal, so for this
simulator (at most K switches, only to completable goals, ending with the goal) it
is an approximation of the true posterior. With p = 0 nothing of this happens: the
bytes are those of a dataset made without the option.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import numpy as np

from cdp_symbolic.artifacts import dumps, staged_dir
from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.learning.io import CARD, FORMAT_ID
from cdp_symbolic.learning.jsonl import DIGITS, JsonlRenderer
from cdp_symbolic.learning.parts import (
    Format,
    GoalPart,
    Progress,
    build_parts,
    concatenate,
    part_counts,
    sequence_hash,
    val_mask,
)
from cdp_symbolic.learning.posterior import PosteriorEngine
from cdp_symbolic.learning.sampler import sample_batch, switching_batch
from cdp_symbolic.policies.bank import PolicyBank

CHUNK = 2048
SCHEMA = {
    "goal": "string: the name of the goal the sequence was sampled from",
    "steps": "list of strings: the steps, in order (s-expressions, agent removed)",
    "posteriors": f"list of length len(steps) of lists of length len(goals): row k is the "
    f"exact Bayes belief b(g | steps[:k+1]) under a uniform prior, goals in "
    f"the card's order, rounded to {DIGITS} significant digits",
}

SWITCH_SCHEMA = {
    "goal": "string: the goal pursued at the end of the sequence (the one it completes)",
    "steps": SCHEMA["steps"],
    "start_goal": "string: the goal the sampled human started with",
    "switches": "list of [step_index, new_goal]: the human took up new_goal just before "
    "steps[step_index] (0-based); at most the card's max_switches",
    "posteriors": f"list of length len(steps) of lists of length len(goals): row k is the "
    f"exact goal-switching belief (SPEC §11, hazard = the card's "
    f"switches.hazard) after steps[:k+1], uniform prior, goals in the card's "
    f"order, rounded to {DIGITS} significant digits",
}


def build_goal_part(
    bank: PolicyBank,
    gi: int,
    per_goal: int,
    seed: int,
    val_fraction: float,
    tmp: Path,
    fmt: Format,
    switch_prob: float = 0.0,
    max_switches: int = 1,
) -> GoalPart:
    """Sample goal ``gi``, compute posteriors, write its train/val part files."""
    if switch_prob > 0.0:
        return _switching_part(
            bank, gi, per_goal, seed, val_fraction, tmp, switch_prob, max_switches
        )
    sample_ss, _ = np.random.SeedSequence([seed, gi]).spawn(2)
    rng = np.random.default_rng(sample_ss)
    seen: set[int] = set()
    engine = PosteriorEngine(bank)
    goal = bank.goals[gi]
    paths = (tmp / f"part-{gi:05d}.train.{fmt.value}", tmp / f"part-{gi:05d}.val.{fmt.value}")
    counts = [0, 0, 0, 0]
    writers = [_writer(p, fmt, bank) for p in paths]
    try:
        for start in range(0, per_goal, CHUNK):
            size = min(CHUNK, per_goal - start)
            seqs, lens = sample_batch(goal, rng, size, engine.pad)
            post = engine.posteriors(seqs, lens)
            hashes = sequence_hash(seqs, lens)
            seen.update(hashes.tolist())
            is_val = val_mask(hashes, val_fraction)
            for k, rows in enumerate((np.flatnonzero(~is_val), np.flatnonzero(is_val))):
                writers[k].write(goal.name, seqs[rows], lens[rows], post[rows])
                counts[k] += len(rows)
                counts[2 + k] += int(lens[rows].sum())
    finally:
        for w in writers:
            w.close()
    return GoalPart(gi, paths[0], paths[1], *counts, distinct=len(seen))


def _switching_part(
    bank: PolicyBank,
    gi: int,
    per_goal: int,
    seed: int,
    val_fraction: float,
    tmp: Path,
    p: float,
    max_switches: int,
) -> GoalPart:
    """:func:`build_goal_part` for a human who starts on ``gi`` and may switch goal."""
    sample_ss, _ = np.random.SeedSequence([seed, gi]).spawn(2)
    rng = np.random.default_rng(sample_ss)
    seen: set[int] = set()
    engine = PosteriorEngine(bank)
    paths = (tmp / f"part-{gi:05d}.train.jsonl", tmp / f"part-{gi:05d}.val.jsonl")
    counts = [0, 0, 0, 0]
    switched = total = 0
    writers = [_SwitchWriter(path, bank) for path in paths]
    try:
        for start in range(0, per_goal, CHUNK):
            size = min(CHUNK, per_goal - start)
            seqs, lens, switches = switching_batch(bank, gi, rng, size, engine.pad, p, max_switches)
            post = engine.switching_posteriors(seqs, lens, p)
            hashes = sequence_hash(seqs, lens)
            seen.update(hashes.tolist())
            switched += sum(1 for sw in switches if sw)
            total += sum(len(sw) for sw in switches)
            is_val = val_mask(hashes, val_fraction)
            for k, rows in enumerate((np.flatnonzero(~is_val), np.flatnonzero(is_val))):
                writers[k].write(
                    gi, seqs[rows], lens[rows], post[rows], [switches[r] for r in rows.tolist()]
                )
                counts[k] += len(rows)
                counts[2 + k] += int(lens[rows].sum())
    finally:
        for w in writers:
            w.close()
    return GoalPart(
        gi, paths[0], paths[1], *counts, distinct=len(seen), switched=switched, switches=total
    )


class _SwitchWriter:
    """JSONL records with ``start_goal`` and ``switches`` between steps and posteriors
    (the readers take the head up to ``"posteriors"`` as JSON, so they pass through)."""

    _CUT = b', "posteriors": [['

    def __init__(self, path: Path, bank: PolicyBank) -> None:
        self.fh = open(path, "wb")
        self.renderer = JsonlRenderer(bank.vocab.steps, bank.names)
        self.names = bank.names

    def write(
        self,
        start: int,
        seqs: np.ndarray,
        lens: np.ndarray,
        post: np.ndarray,
        switches: list[list[tuple[int, int]]],
    ) -> None:
        final = np.array([sw[-1][1] if sw else start for sw in switches], dtype=np.intp)
        lines: list[bytes] = [b""] * len(seqs)
        for g in np.unique(final).tolist():
            rows = np.flatnonzero(final == g)
            text = self.renderer.render(g, seqs[rows], lens[rows], post[rows])
            for r, line in zip(rows.tolist(), text.split(b"\n")[:-1], strict=True):
                lines[r] = line
        for r, line in enumerate(lines):
            extra = (
                ', "start_goal": '
                + json.dumps(self.names[start], ensure_ascii=False)
                + ', "switches": '
                + json.dumps([[k, self.names[g]] for k, g in switches[r]], ensure_ascii=False)
            ).encode()
            self.fh.write(line.replace(self._CUT, extra + self._CUT, 1) + b"\n")

    def close(self) -> None:
        self.fh.close()


class _JsonlWriter:
    def __init__(self, path: Path, bank: PolicyBank) -> None:
        self.fh = open(path, "wb")
        self.renderer = JsonlRenderer(bank.vocab.steps, bank.names)
        self.goal_index = {n: i for i, n in enumerate(bank.names)}

    def write(self, goal: str, seqs: np.ndarray, lens: np.ndarray, post: np.ndarray) -> None:
        self.fh.write(self.renderer.render(self.goal_index[goal], seqs, lens, post))

    def close(self) -> None:
        self.fh.close()


def _writer(path: Path, fmt: Format, bank: PolicyBank):
    if fmt is Format.PARQUET:
        from cdp_symbolic.learning.io import ParquetWriter

        return ParquetWriter(path, bank.vocab.steps)
    return _JsonlWriter(path, bank)


def _run_goal(args: tuple) -> GoalPart:
    return build_goal_part(*args)


def build_dataset(
    bank: PolicyBank,
    out: Path,
    *,
    per_goal: int,
    seed: int,
    domain: str,
    domain_hash: str,
    fmt: Format = Format.JSONL,
    workers: int = 1,
    val_fraction: float = 0.2,
    progress: Progress | None = None,
    switch_prob: float = 0.0,
    max_switches: int = 1,
) -> dict:
    """Write ``out/{train,val}.<fmt>`` and ``out/dataset.json``; return the card.

    ``switch_prob`` > 0: a human who may change goal (at most ``max_switches`` times);
    see the module docstring. The card then has ``switches``.
    """
    if per_goal < 1:
        raise CdpInputError(f"expected --per-goal >= 1, found {per_goal}", param="per_goal")
    if workers < 1:
        raise CdpInputError(f"expected --workers >= 1, found {workers}", param="workers")
    switching = switch_prob > 0.0
    if switching and fmt is Format.PARQUET:
        raise CdpInputError(
            "--switch-prob writes JSONL only (the Parquet schema has no "
            "switches); use --format jsonl",
            param="format",
        )
    if switching and max_switches < 1:
        raise CdpInputError(
            f"expected --max-switches >= 1, found {max_switches}", param="max_switches"
        )
    if fmt is Format.PARQUET:
        from cdp_symbolic.learning.io import require_pyarrow

        require_pyarrow()
    t0 = time.perf_counter()
    n = len(bank)
    with staged_dir(Path(out)) as tmp:
        parts_dir = tmp / ".parts"
        parts_dir.mkdir()
        # the bank (~100 kB pickled) travels with each job: no per-process globals
        extra = (switch_prob, max_switches) if switching else ()
        jobs = [(bank, gi, per_goal, seed, val_fraction, parts_dir, fmt, *extra) for gi in range(n)]
        parts = build_parts(_run_goal, jobs, workers, progress, "sampling")
        files = {}
        for split in ("train", "val"):
            name = f"{split}.{fmt.value}"
            concatenate(
                [p.train_path if split == "train" else p.val_path for p in parts], tmp / name, fmt
            )
            files[split] = name
        shutil.rmtree(parts_dir)
        card = {
            "format": FORMAT_ID,
            "file_format": fmt.value,
            "domain": domain,
            "domain_hash": domain_hash,
            "seed": seed,
            "per_goal": per_goal,
            "val_fraction": val_fraction,
            "split": "by sequence hash (a sequence is never in both splits)",
            "files": files,
            "counts": part_counts(bank, parts, per_goal),
            "mean_length": sum(p.steps_train + p.steps_val for p in parts) / (n * per_goal),
            "goals": list(bank.names),
            "vocab": list(bank.vocab.steps),
            "schema": SCHEMA,
            "posterior_digits": DIGITS,
            "workers": workers,
            "seconds": round(time.perf_counter() - t0, 3),
        }
        if switching:
            card["schema"] = SWITCH_SCHEMA
            card["switches"] = {
                "switch_prob": switch_prob,
                "max_switches": max_switches,
                "hazard": switch_prob,
                "per_goal_counts_by": "start_goal",
                "sequences_with_a_switch": sum(p.switched for p in parts),
                "total": sum(p.switches for p in parts),
                "posteriors": "exact under the switching filter (any number of switches, "
                "to any other goal); an approximation of this simulator's "
                "posterior (docs/switching.md)",
            }
        (tmp / CARD).write_text(dumps(card), encoding="utf-8")
    return card
