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

Goal changes (SPEC §11, docs/switching.md): every turn is ranked against the human's
final goal. For the episode's last switch (whose new goal is the final one), with
``c_j`` the top-1 credit after the j-th human step from the switch on (j = 1 is the
step the human takes right after switching), ``redetected = 1 - prod_j (1 - c_j)`` is
the probability that the MAP goal becomes the new goal before the episode ends and
``detection_delay = sum_j j c_j prod_{i<j} (1 - c_i) / redetected`` the expected number
of human steps until it does, given that it does (None when it never does). Without
ties these are 1 or 0 and the plain count. ``robot_wasted`` counts the robot's steps
outside the final goal.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from cdp_symbolic.scenarios.collab import Episode
from cdp_symbolic.stats import mean_sd, mean_se  # noqa: F401 - their home is stats.py

METRICS = (
    "first_correct",
    "last_incorrect",
    "extra_steps",
    "pct_correct",
    "first_correct_top3",
    "last_incorrect_top3",
    "pct_correct_top3",
)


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


def detection(episode: Episode) -> tuple[float, float | None] | None:
    """(redetected, detection_delay) for the episode's last switch; None: no switch."""
    if not episode.switches:
        return None
    start = episode.switches[-1].t
    miss, total, j = 1.0, 0.0, 0
    for turn in episode.turns:
        if turn.t < start or turn.agent != episode.human:
            continue  # robot steps are no evidence: the MAP goal moves on human steps
        j += 1
        c = turn.credit(1)
        total += j * c * miss
        miss *= 1.0 - c
    hit = 1.0 - miss
    return hit, (total / hit if hit > 0 else None)


def redetected(episode: Episode) -> float | None:
    """P(the MAP goal becomes the new goal after the last switch); None: no switch."""
    d = detection(episode)
    return None if d is None else d[0]


def detection_delay(episode: Episode) -> float | None:
    """Expected human steps from the last switch until the MAP goal is the new goal,
    given that this happens; None without a switch or a redetection."""
    d = detection(episode)
    return None if d is None else d[1]


def robot_wasted(episode: Episode) -> int:
    """The robot's steps outside the (final) goal."""
    return len(episode.robot_off_goal)


def episode_metrics(episode: Episode) -> dict[str, float]:
    return {
        "first_correct": first_correct(episode),
        "last_incorrect": last_incorrect(episode),
        "extra_steps": extra_steps(episode),
        "pct_correct": pct_correct(episode),
        "first_correct_top3": first_correct(episode, 3),
        "last_incorrect_top3": last_incorrect(episode, 3),
        "pct_correct_top3": pct_correct(episode, 3),
    }


def aggregate(episodes: Sequence[Episode]) -> dict[str, dict[str, float]]:
    """Mean and sd of every metric over episodes (e.g. goals x trials of one method)."""
    per = [episode_metrics(e) for e in episodes]
    return {m: mean_sd([p[m] for p in per]) for m in METRICS}
