"""Collaborative metrics as pure functions of one episode (Sec. 4.5, SPEC §8).

Timesteps are joint turns, 1-based; the robot's guess at turn t is the belief's
ranking after turn t.

Tie convention (shared with ``learning.metrics``, the ``cdp eval-predictor`` figures):
a guess tied with the true goal gets its share, the probability that a uniformly
random tie-break puts the true goal in the top k: ``c_t = clip((k - ahead) / tied)``
with ``ahead`` the goals strictly more likely and ``tied`` those as likely (itself
included). With the tie-breaks independent across turns, ``pct_correct`` is the mean
credit, ``first_correct`` the expected first correct turn and ``last_incorrect`` the
expected last incorrect one; without ties these are the plain counts. A goal never
guessed correctly has ``first_correct = T + 1``; a goal never guessed wrongly has
``last_incorrect = 0``. Nothing here returns NaN.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from cdp_symbolic.scenarios.collab import Episode

METRICS = ("first_correct", "last_incorrect", "extra_steps", "pct_correct",
           "first_correct_top3", "last_incorrect_top3", "pct_correct_top3")


def credits(episode: Episode, k: int = 1) -> list[float]:
    """Per turn, P(the true goal is in the top-k guess) under a random tie-break."""
    return [t.credit(k) for t in episode.turns]


def first_correct(episode: Episode, k: int = 1) -> float:
    """E[first turn with a correct guess] = sum_t t c_t prod_{u<t} (1 - c_u)
    + (T + 1) prod_u (1 - c_u)."""
    miss, total = 1.0, 0.0
    cs = credits(episode, k)
    for t, c in enumerate(cs, start=1):
        total += t * c * miss
        miss *= 1.0 - c
    return total + (len(cs) + 1) * miss


def last_incorrect(episode: Episode, k: int = 1) -> float:
    """E[last turn with a wrong guess] = sum_t t (1 - c_t) prod_{u>t} c_u."""
    hit, total = 1.0, 0.0
    cs = credits(episode, k)
    for t in range(len(cs), 0, -1):
        c = cs[t - 1]
        total += t * (1.0 - c) * hit
        hit *= c
    return total


def pct_correct(episode: Episode, k: int = 1) -> float:
    cs = credits(episode, k)
    return 100.0 * math.fsum(cs) / len(cs) if cs else 0.0


def extra_steps(episode: Episode) -> int:
    """Steps taken by both agents beyond the goal's own steps."""
    return episode.steps_taken - episode.goal_steps


def episode_metrics(episode: Episode) -> dict[str, float]:
    return {
        "first_correct": first_correct(episode), "last_incorrect": last_incorrect(episode),
        "extra_steps": extra_steps(episode), "pct_correct": pct_correct(episode),
        "first_correct_top3": first_correct(episode, 3),
        "last_incorrect_top3": last_incorrect(episode, 3),
        "pct_correct_top3": pct_correct(episode, 3),
    }


def mean_sd(values: Sequence[float]) -> dict[str, float]:
    """Mean and sample standard deviation (0 for fewer than two values)."""
    n = len(values)
    if n == 0:
        return {"mean": 0.0, "sd": 0.0, "n": 0}
    mean = math.fsum(values) / n
    sd = math.sqrt(math.fsum((v - mean) ** 2 for v in values) / (n - 1)) if n > 1 else 0.0
    return {"mean": mean, "sd": sd, "n": n}


def mean_se(values: Sequence[float]) -> dict[str, float]:
    """Mean and standard error of the mean."""
    ms = mean_sd(values)
    n = ms["n"]
    return {"mean": ms["mean"], "se": ms["sd"] / math.sqrt(n) if n > 1 else 0.0, "n": n}


def aggregate(episodes: Sequence[Episode]) -> dict[str, dict[str, float]]:
    """Mean and sd of every metric over episodes (e.g. goals x trials of one method)."""
    per = [episode_metrics(e) for e in episodes]
    return {m: mean_sd([p[m] for p in per]) for m in METRICS}
