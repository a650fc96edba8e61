"""Training sequences from simulated joint episodes: ``cdp dataset --joint``.

In the loop, a learned predictor sees the human's steps only (paper, Sec. 4), while
the robot's steps change the done-set and so what the human can still do next. A solo
dataset (:mod:`cdp_symbolic.learning.dataset`) never shows that. Here goal ``i``'s
``per_goal`` sequences are the human-only subsequences of collaborative episodes
(:func:`cdp_symbolic.evaluation.runner.run_here`) whose robot cycles through a stated
list of methods, episode ``k`` playing ``robots[k % len(robots)]``. After each human
step the record holds the exact belief of the *joint* filter
(:class:`cdp_symbolic.inference.tracker.Tracker`: robot steps update the done-set and
the state but are no evidence), which is what a human-steps-only predictor in the
loop should output.

Episode ``k`` of goal ``i`` draws from ``SeedSequence([seed, i, k])`` (the runner's
episode stream, trial = k), so the bytes do not depend on ``workers``. The split is
the solo datasets' hash split on the human's steps: one human sequence is never in
both splits, whatever the robot did around it.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import numpy as np

from cdp_symbolic.artifacts import dumps, staged_dir
from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.grounding.task import GroundTask
from cdp_symbolic.inference.tracker import Tracker
from cdp_symbolic.learning.dataset import CHUNK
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
from cdp_symbolic.policies.bank import PolicyBank

JOINT_ROBOTS = ("cdp", "recursive-bayes", "passive")

JOINT_SCHEMA = {
    "goal": "string: the simulated human's goal (the episode completes it)",
    "steps": "list of strings: the human's steps only, in order (s-expressions, agent "
    "removed): what a predictor in the loop sees",
    "robot": "string: the robot method of this episode (the card's joint.robots, cycled)",
    "episode": "int: k, the episode's index within its goal; its randomness is "
    "SeedSequence([seed, goal index, k])",
    "turns": "list of [agent, step or null]: the whole joint episode, human first, one "
    "turn each; null is a robot pass",
    "posteriors": f"list of length len(steps) of lists of length len(goals): row k is the "
    f"exact belief of the joint filter just after steps[k] (robot steps "
    f"change the done-set, they are not evidence), uniform prior, goals in "
    f"the card's order, rounded to {DIGITS} significant digits",
}


def check_robots(robots: tuple[str, ...]) -> tuple[str, ...]:
    """Registry names for ``robots`` (old aliases resolved); an input error otherwise."""
    from cdp_symbolic.baselines.registry import ALIASES, METHODS, resolve
    from cdp_symbolic.errors import suggest

    if not robots:
        raise CdpInputError("no robot method given", param="robots")
    out = []
    for name in robots:
        if name not in METHODS and name not in ALIASES:
            raise CdpInputError(
                f"unknown robot method {name!r}; expected one of {sorted(METHODS)}",
                param="robots",
                hint=suggest(name, list(METHODS)),
            )
        out.append(resolve(name)[0])
    return tuple(out)


def replay_posteriors(
    task: GroundTask, bank: PolicyBank, turns: list[tuple[str, str | None]]
) -> tuple[list[str], np.ndarray]:
    """The human's steps of a joint episode and the exact joint-filter belief after each
    (a fresh :class:`Tracker`, as the runner builds it: uniform prior, epsilon 0)."""
    pairs = list(Tracker(task, bank).human_beliefs(turns))
    steps = [s for s, _ in pairs]
    return steps, np.array([b for _, b in pairs]).reshape(len(pairs), len(bank))


def build_joint_part(
    task: GroundTask,
    bank: PolicyBank,
    gi: int,
    per_goal: int,
    seed: int,
    val_fraction: float,
    tmp: Path,
    robots: tuple[str, ...],
) -> GoalPart:
    """Play goal ``gi``'s ``per_goal`` episodes, write its train/val part files."""
    from cdp_symbolic.evaluation.runner import Job, run_here

    paths = (tmp / f"part-{gi:05d}.train.jsonl", tmp / f"part-{gi:05d}.val.jsonl")
    renderer = JsonlRenderer(bank.vocab.steps, bank.names)
    counts = [0, 0, 0, 0]
    seen: set[int] = set()
    fhs = [open(p, "wb") for p in paths]
    try:
        for start in range(0, per_goal, CHUNK):
            jobs = [
                Job(robots[k % len(robots)], gi, k)
                for k in range(start, min(per_goal, start + CHUNK))
            ]
            episodes = run_here(task, bank, jobs, seed)
            turns = [[(t.agent, t.step) for t in ep.turns] for ep in episodes]
            replays = [replay_posteriors(task, bank, tt) for tt in turns]
            width = max(len(s) for s, _ in replays)
            seqs = np.zeros((len(jobs), width), dtype=np.int64)
            lens = np.array([len(s) for s, _ in replays], dtype=np.int64)
            post = np.zeros((len(jobs), width, len(bank)))
            for r, (steps, rows) in enumerate(replays):
                seqs[r, : len(steps)] = [bank.vocab.index[s] for s in steps]
                post[r, : len(steps)] = rows
            lines = renderer.render(gi, seqs, lens, post).split(b"\n")[:-1]
            hashes = sequence_hash(seqs, lens)
            seen.update(hashes.tolist())
            is_val = val_mask(hashes, val_fraction)
            for r, line in enumerate(lines):
                k = int(is_val[r])
                extra = {
                    "robot": jobs[r].method,
                    "episode": jobs[r].trial,
                    "turns": [list(t) for t in turns[r]],
                }
                fhs[k].write(_with_extra(line, extra) + b"\n")
                counts[k] += 1
                counts[2 + k] += int(lens[r])
    finally:
        for fh in fhs:
            fh.close()
    return GoalPart(gi, paths[0], paths[1], *counts, distinct=len(seen))


_CUT = b', "posteriors": [['


def _with_extra(line: bytes, extra: dict) -> bytes:
    """Insert ``extra`` keys just before ``posteriors`` (the readers take the head up to
    it as JSON, so they pass through, as the switching datasets' keys do)."""
    text = json.dumps(extra, ensure_ascii=False)[1:-1].encode()
    return line.replace(_CUT, b", " + text + _CUT, 1)


def _run_part(args: tuple) -> GoalPart:
    return build_joint_part(*args)


def build_joint_dataset(
    task: GroundTask,
    bank: PolicyBank,
    out: Path,
    *,
    per_goal: int,
    seed: int,
    domain: str,
    domain_hash: str,
    robots: tuple[str, ...] = JOINT_ROBOTS,
    workers: int = 1,
    val_fraction: float = 0.2,
    progress: Progress | None = None,
) -> dict:
    """Write ``out/{train,val}.jsonl`` and ``out/dataset.json`` from joint episodes;
    return the card (its ``joint`` entry states the robot mix)."""
    robots = check_robots(tuple(robots))
    t0 = time.perf_counter()
    n = len(bank)
    with staged_dir(Path(out)) as tmp:
        parts_dir = tmp / ".parts"
        parts_dir.mkdir()
        jobs = [
            (task, bank, gi, per_goal, seed, val_fraction, parts_dir, robots) for gi in range(n)
        ]
        parts = build_parts(_run_part, jobs, workers, progress, "episodes")
        files = {"train": "train.jsonl", "val": "val.jsonl"}
        concatenate([p.train_path for p in parts], tmp / files["train"], Format.JSONL)
        concatenate([p.val_path for p in parts], tmp / files["val"], Format.JSONL)
        shutil.rmtree(parts_dir)
        per_robot = {
            r: sum(1 for k in range(per_goal) if robots[k % len(robots)] == r) * n
            for r in dict.fromkeys(robots)
        }
        card = {
            "format": FORMAT_ID,
            "file_format": "jsonl",
            "domain": domain,
            "domain_hash": domain_hash,
            "seed": seed,
            "per_goal": per_goal,
            "val_fraction": val_fraction,
            "split": "by sequence hash of the human's steps (a sequence is never in both splits)",
            "files": files,
            "counts": part_counts(bank, parts, per_goal),
            "mean_length": sum(p.steps_train + p.steps_val for p in parts) / (n * per_goal),
            "goals": list(bank.names),
            "vocab": list(bank.vocab.steps),
            "schema": JOINT_SCHEMA,
            "posterior_digits": DIGITS,
            "workers": workers,
            "joint": {
                "robots": list(robots),
                "assignment": "episode k plays robots[k % len(robots)]",
                "episodes_per_robot": per_robot,
                "human": "follows its goal's CC-HTN exactly (epsilon 0), moves first",
                "posteriors": "exact joint filter (Tracker, uniform prior): robot steps "
                "change the done-set, not the belief",
                "options": "cdp eval defaults (EvalOptions())",
            },
            "seconds": round(time.perf_counter() - t0, 3),
        }
        (tmp / CARD).write_text(dumps(card), encoding="utf-8")
    return card
