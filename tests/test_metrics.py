"""Metrics on hand-made traces (SPEC §8)."""

from __future__ import annotations

import pytest

from cdp_symbolic.evaluation.metrics import (
    episode_metrics,
    extra_steps,
    first_correct,
    last_incorrect,
    mean_sd,
    pct_correct,
)
from cdp_symbolic.scenarios.collab import Episode, TurnRecord


def ep(ranks, steps=None, goal_steps=3):
    steps = steps or ["(s)"] * len(ranks)
    turns = tuple(TurnRecord(i + 1, "human" if i % 2 == 0 else "robot", s, (("g", 1.0),), r)
                  for i, (r, s) in enumerate(zip(ranks, steps, strict=True)))
    return Episode("g", "m", 0, goal_steps, turns)


def test_first_and_last_guesses() -> None:
    e = ep([2, 1, 4, 1, 1])
    assert first_correct(e) == 2 and last_incorrect(e) == 3
    assert first_correct(e, 3) == 1 and last_incorrect(e, 3) == 3
    assert pct_correct(e) == pytest.approx(60.0) and pct_correct(e, 3) == pytest.approx(80.0)


def test_never_right_and_never_wrong() -> None:
    assert first_correct(ep([5, 5])) == 3
    assert last_incorrect(ep([1, 1])) == 0


def test_extra_steps_count_passes_as_nothing() -> None:
    e = ep([1, 1, 1, 1, 1], ["(a)", "(x)", "(b)", None, "(c)"], goal_steps=3)
    assert extra_steps(e) == 1
    assert set(episode_metrics(e)) >= {"first_correct", "pct_correct_top3"}


def test_mean_sd() -> None:
    assert mean_sd([1.0, 3.0]) == {"mean": 2.0, "sd": pytest.approx(2 ** 0.5), "n": 2}
    assert mean_sd([]) == {"mean": 0.0, "sd": 0.0, "n": 0}
