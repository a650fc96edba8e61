"""Run goals x trials x methods, in parallel with joblib, in a fixed order.

Each episode's randomness comes from ``SeedSequence([seed, goal, trial])``: every
method faces the same human draws, and the results do not depend on ``workers``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from cdp_symbolic.evaluation.options import EvalOptions
from cdp_symbolic.grounding.task import GroundTask
from cdp_symbolic.policies.bank import PolicyBank
from cdp_symbolic.scenarios.collab import Episode
from cdp_symbolic.session.collab import (  # noqa: F401 - episode_rng, fit_ngram: re-exported
    NGRAM_N,
    NGRAM_SAMPLES,
    CollabSession,
    Workbench,
    episode_rng,
    fit_ngram,
)


@dataclass(frozen=True, slots=True)
class Job:
    method: str
    goal: int
    trial: int


def run_here(
    task: GroundTask,
    bank: PolicyBank,
    jobs: Sequence[Job],
    seed: int,
    options: EvalOptions = EvalOptions(),  # noqa: B008 - frozen value
    predictor: Any = None,
) -> list[Episode]:
    """Every job's episode, in job order, in this process (``run_jobs`` ships chunks of
    jobs here; an episode's bytes do not depend on the chunking). Each episode is a
    :class:`~cdp_symbolic.session.CollabSession` with a simulated human, driven to the
    end: the loop a live session runs."""
    wb = Workbench(task, bank, options, seed, predictor)
    return [play_job(wb, job) for job in jobs]


def play_job(wb: Workbench, job: Job) -> Episode:
    """Job ``job``'s episode: a simulated-human session played to the end."""
    s = CollabSession(
        None, job.method, wb.options, wb.seed, job.goal, True, job.trial, workbench=wb
    )
    while not s.finished:
        if s.turn == "human":
            s.human_turn()
        else:
            s.robot_turn()
    return s.episode()


def plan_jobs(
    methods: Sequence[str], n_goals: int, trials: int, goals: Sequence[int] | None = None
) -> list[Job]:
    gs = list(goals) if goals is not None else list(range(n_goals))
    return [Job(m, g, t) for m in methods for g in gs for t in range(trials)]


def run_jobs(
    task: GroundTask,
    bank: PolicyBank,
    jobs: Sequence[Job],
    seed: int,
    workers: int = 1,
    options: EvalOptions = EvalOptions(),  # noqa: B008 - frozen value
    progress: Callable[[int, int], None] | None = None,
    predictor: Any = None,
) -> list[Episode]:
    """Every job's episode, in job order, under one study configuration ``options``.
    ``predictor`` (a learned goal predictor with ``predict_proba``) replaces the exact
    belief b(.|H) of the robot."""
    # about 8 chunks per worker: each chunk ships the task and bank to a worker once.
    # Chunking changes only which caches are shared, never an episode's bytes.
    size = max(4, -(-len(jobs) // (8 * max(1, workers))))
    chunks = [list(jobs[i : i + size]) for i in range(0, len(jobs), size)]
    results: list[Episode] = []

    def gen() -> Iterator[list[Episode]]:
        if workers <= 1:
            for c in chunks:
                yield run_here(task, bank, c, seed, options, predictor)
            return
        from joblib import Parallel, delayed

        par = Parallel(n_jobs=workers, return_as="generator")
        yield from par(delayed(run_here)(task, bank, c, seed, options, predictor) for c in chunks)

    for eps in gen():
        results.extend(eps)
        if progress is not None:
            progress(len(results), len(jobs))
    return results
