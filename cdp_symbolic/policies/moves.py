"""What an agent can do now: its applicable ground actions whose step is not done yet.

One definition shared by the belief tracker, the planner's expander and the
executability check, so that they cannot drift apart.
"""

from __future__ import annotations

from dataclasses import dataclass

from cdp_symbolic.grounding.task import GroundTask
from cdp_symbolic.policies.bank import StepVocab
from cdp_symbolic.types import DoneSet, State


@dataclass(frozen=True, slots=True)
class Move:
    """``agent`` does ``step`` via ground action ``action``; ``bit`` is the step's
    vocabulary bit (None: a step outside the vocabulary, never marked done)."""

    agent: str
    step: str
    action: int
    bit: int | None


def is_open(task: GroundTask, vocab: StepVocab, state: State, done: DoneSet, action: int) -> bool:
    """Ground action ``action`` is applicable in ``state`` and its step is not in ``done``
    (a step outside the vocabulary is never done)."""
    act = task.actions[action]
    if not act.applicable(state):
        return False
    bit = vocab.index.get(act.step)
    return bit is None or not (done >> bit) & 1


def open_moves(
    task: GroundTask, vocab: StepVocab, state: State, done: DoneSet, agent: str | None
) -> list[Move]:
    """Every move of ``agent`` that :func:`is_open` allows, by ascending action index (the
    tracker counts a step outside the vocabulary as a move that carries no evidence)."""
    index = vocab.index
    out = []
    for a in task.applicable(state):
        act = task.actions[a]
        if act.agent != agent:
            continue
        bit = index.get(act.step)
        if bit is None or not (done >> bit) & 1:  # is_open, applicability already known
            out.append(Move(act.agent, act.step, a, bit))
    return out
