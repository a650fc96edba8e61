"""Replay a joint history on the grounded PDDL task while filtering the belief.

The tracker holds the PDDL state, the done-set (and which of its steps the human did:
``human_done``, what pi needs at done-sets that robot steps reach, SPEC §2) and the
belief; it refuses a step that is unknown, already done, or not applicable, naming the
first bad step.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.grounding.task import GroundTask
from cdp_symbolic.inference.belief import Update, uniform, update
from cdp_symbolic.inference.history import Turn, parse_history  # noqa: F401 - re-exported
from cdp_symbolic.policies.bank import PolicyBank
from cdp_symbolic.policies.moves import open_moves


def _normalised(p: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    p = np.clip(np.nan_to_num(np.asarray(p, float), nan=0.0), 0.0, None)
    z = p.sum()
    return p / z if z > 0 else fallback


@dataclass
class Tracker:
    """PDDL state + done-set + belief after a joint history."""

    task: GroundTask
    bank: PolicyBank
    human: str = "human"
    epsilon: float = 0.0
    state: int = 0
    done: int = 0
    belief: np.ndarray = field(default_factory=lambda: np.zeros(0))
    history: list[Turn] = field(default_factory=list)
    inconsistent: int = 0
    # A learned goal predictor standing in for the exact filter (Sec. 4.3.1): maps the
    # human's steps so far (never the robot's) to b(.|H). None: the exact Bayes filter.
    predictor: Callable[[list[str]], np.ndarray] | None = None
    # goal-switching hazard of the exact filter (SPEC §11); 0: the human keeps one goal
    hazard: float = 0.0
    # the steps of ``done`` that the human did (SPEC §2: D records who did each step)
    human_done: int = 0

    def __post_init__(self) -> None:
        if not self.history:
            self.state = self.task.init
            self.belief = uniform(self.bank)

    def copy(self) -> Tracker:
        return Tracker(
            self.task,
            self.bank,
            self.human,
            self.epsilon,
            self.state,
            self.done,
            self.belief.copy(),
            list(self.history),
            self.inconsistent,
            self.predictor,
            self.hazard,
            self.human_done,
        )

    def human_steps(self) -> list[int]:
        """Action indices the human can do now (applicable, step not yet done)."""
        return [
            m.action
            for m in open_moves(self.task, self.bank.vocab, self.state, self.done, self.human)
        ]

    def apply(self, agent: str, step: str) -> Update | None:
        """Do one turn; returns the belief update for a human step, None for others."""
        k = len(self.history) + 1
        where = f"history step {k} ({agent}:{step})"
        a = self.task.step_action(agent, step)
        if a is None:
            raise CdpInputError(
                f"{where}: no such ground action for agent {agent!r}", path="--history"
            )
        bit = self.bank.vocab.index.get(step)
        if bit is not None and (self.done >> bit) & 1:
            raise CdpInputError(f"{where}: the step was already done", path="--history")
        if not self.task.actions[a].applicable(self.state):
            raise CdpInputError(
                f"{where}: not applicable in the PDDL state reached so far", path="--history"
            )
        result = None
        if agent == self.human and bit is not None:
            n_app = len(self.human_steps()) if self.epsilon > 0 else 0
            result = update(
                self.bank,
                self.belief,
                bit,
                self.done,
                self.epsilon,
                n_app,
                hazard=self.hazard,
                human=self.human_done,
            )
            self.belief = result.belief
            self.inconsistent += result.inconsistent
        self.state = self.task.successor(self.state, a)
        if bit is not None:
            self.done |= 1 << bit
            if agent == self.human:
                self.human_done |= 1 << bit
        self.history.append(Turn(agent, step))
        if self.predictor is not None and agent == self.human:
            # bel(H^{0:t-1}) is over the human's actions only (paper, Sec. 4): the
            # robot's own steps are no evidence of the human's goal
            self.belief = _normalised(
                self.predictor([t.step for t in self.history if t.agent == self.human]), self.belief
            )
        return result

    def replay(self, turns: list[Turn]) -> Tracker:
        for t in turns:
            self.apply(t.agent, t.step)
        return self

    def human_beliefs(
        self, turns: Iterable[tuple[str, str | None]]
    ) -> Iterator[tuple[str, np.ndarray]]:
        """Apply ``(agent, step)`` turns (``None``: a pass) and yield ``(step, belief)``
        after each of the human's steps; the belief is a copy."""
        for agent, step in turns:
            if step is None:
                continue
            self.apply(agent, step)
            if agent == self.human:
                yield step, self.belief.copy()
