"""Run goals x trials x methods, in parallel with joblib, in a fixed order.

Each episode's randomness comes from ``SeedSequence([seed, goal, trial])``: every
method faces the same human draws, and the results do not depend on ``workers``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cdp_symbolic.baselines.registry import get as get_method
from cdp_symbolic.evaluation.options import EvalOptions
from cdp_symbolic.grounding.task import GroundTask
from cdp_symbolic.inference.tracker import Tracker
from cdp_symbolic.planning.tree import Expander
from cdp_symbolic.policies.bank import PolicyBank
from cdp_symbolic.scenarios.collab import Context, Episode, run_episode


@dataclass(frozen=True, slots=True)
class Job:
    method: str
    goal: int
    trial: int


def episode_rng(seed: int, goal: int, trial: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, goal, trial]))


NGRAM_N = 4
NGRAM_SAMPLES = 300


def fit_ngram(
    bank: PolicyBank, seed: int, samples: int = NGRAM_SAMPLES, n: int = NGRAM_N
) -> Callable[[list[str], set[str]], dict[str, float]]:
    """The paper's n-gram next-step model, fitted offline on uniform samples per goal."""
    from cdp_symbolic.inference.ngram import NGramModel
    from cdp_symbolic.policies.sampling import sample_steps

    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x9E3779B9]))
    model = NGramModel(n=n, backoff=False).fit(
        s for g in bank.goals for s in sample_steps(g, rng, samples)
    )

    def predict(history: list[str], done: set[str]) -> dict[str, float]:
        return model.next_steps(history, exclude=done)[0]

    return predict


def run_here(
    task: GroundTask,
    bank: PolicyBank,
    jobs: Sequence[Job],
    seed: int,
    options: EvalOptions = EvalOptions(),  # noqa: B008 - frozen value
    predictor: Any = None,
) -> list[Episode]:
    """Every job's episode, in job order, in this process (``run_jobs`` ships chunks of
    jobs here; an episode's bytes do not depend on the chunking)."""
    out = []
    belief_fn = None
    if predictor is not None:

        def belief_fn(steps: list[str]) -> np.ndarray:
            return predictor.predict_proba([steps])[0]

    expanders: dict[str, Expander] = {}
    ngram = None
    costs = options.cost_options()
    hazard, switching = options.filter_hazard, options.switching()
    for job in jobs:
        method = get_method(job.method)
        tree = options.tree(method.tree)
        if options.needs_ngram(method.tree) and ngram is None:
            ngram = fit_ngram(bank, seed)
        ex = expanders.setdefault(
            job.method, Expander(task, bank, tree, ngram=ngram, hazard=hazard)
        )
        # every collaborative method reads this one filter (and its hazard)
        ctx = Context(
            Tracker(task, bank, epsilon=options.epsilon, predictor=belief_fn, hazard=hazard),
            ex,
            job.goal,
        )
        out.append(
            run_episode(
                ctx,
                method.build(bank, costs),
                job.goal,
                episode_rng(seed, job.goal, job.trial),
                job.method,
                job.trial,
                options.epsilon,
                switching,
            )
        )
    return out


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
