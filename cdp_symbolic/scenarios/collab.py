"""Collaborative turn-taking episodes (Sec. 4.3, SPEC §3 and §8).

The simulated human holds a true goal and follows its CC-HTN: at done-set D it
takes s with probability pi_g(s | D) among the enabled steps that are applicable in
the PDDL state (optionally mixed with epsilon-uniform noise). The human moves first;
the robot plans on its turn. The episode ends when every step of the goal is done.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from cdp_symbolic.errors import CdpError
from cdp_symbolic.inference.belief import top_k
from cdp_symbolic.inference.tracker import Tracker
from cdp_symbolic.planning.tree import Expander
from cdp_symbolic.policies.bank import PolicyBank
from cdp_symbolic.policies.moves import Move


class StuckError(CdpError):
    """No enabled step of the human's goal is applicable: reported, never looped on."""


@dataclass(frozen=True, slots=True)
class Decision:
    """The robot's move (None: pass) and what it weighed."""

    move: Move | None
    terms: dict[str, float]
    considered: tuple[tuple[str, float], ...] = ()


@dataclass
class Context:
    tracker: Tracker
    expander: Expander
    true_goal: int | None = None  # read by the oracle only
    # the robot's tie-break draws (Ties.RANDOM): a stream of its own, spawned from the
    # episode's generator, so that the human's draws stay the same for every method
    tie_rng: np.random.Generator | None = None


class RobotPolicy(Protocol):
    def decide(self, ctx: Context, rng: np.random.Generator) -> Decision: ...


@dataclass(frozen=True, slots=True)
class TurnRecord:
    """One turn of the trace: who did what, the belief's top 3 after it, the terms."""

    t: int
    agent: str
    step: str | None
    top3: tuple[tuple[str, float], ...]
    rank: int = 0  # the true goal's pessimistic rank: 1 + goals with b >= its b
    terms: dict[str, float] = field(default_factory=dict)
    considered: tuple[tuple[str, float], ...] = ()
    # goals strictly more likely than the true goal (None: rank - 1, no tie), and goals
    # as likely as it, itself included
    ahead: int | None = None
    tied: int = 1

    def credit(self, k: int = 1) -> float:
        """P(the true goal is in a top-k guess) under a uniformly random tie-break."""
        if self.ahead is None:
            return 1.0 if 0 < self.rank <= k else 0.0
        return min(1.0, max(0.0, (k - self.ahead) / self.tied)) if self.tied > 0 else 0.0

    def to_json(self) -> dict[str, Any]:
        return {"t": self.t, "agent": self.agent, "step": self.step,
                "top3": [[g, round(p, 6)] for g, p in self.top3], "rank": self.rank,
                "terms": {k: round(float(v), 6) for k, v in self.terms.items()},
                "considered": [[s, round(float(v), 6)] for s, v in self.considered],
                "ahead": self.rank - 1 if self.ahead is None else self.ahead,
                "tied": self.tied}


@dataclass(frozen=True, slots=True)
class Episode:
    goal: str
    method: str
    trial: int
    goal_steps: int
    turns: tuple[TurnRecord, ...]

    @property
    def steps_taken(self) -> int:
        return sum(1 for t in self.turns if t.step is not None)

    @property
    def tie_decisions(self) -> int:
        """Robot turns at which two or more first moves tied for the best cost, so the
        tie rule (candidate order or a seeded draw) decided."""
        return sum(1 for t in self.turns if t.terms.get("ties", 1) >= 2)

    def to_json(self) -> dict[str, Any]:
        return {"goal": self.goal, "method": self.method, "trial": self.trial,
                "goal_steps": self.goal_steps, "steps_taken": self.steps_taken,
                "tie_decisions": self.tie_decisions,
                "turns": [t.to_json() for t in self.turns]}


TIE = 1e-9  # relative: beliefs this close to the true goal's tie with it


def standing(belief: np.ndarray, goal: int) -> tuple[int, int]:
    """(goals strictly more likely than ``goal``, goals tied with it, itself included);
    the same tie tolerance as learning.metrics.topk_credit."""
    p = belief[goal]
    tol = TIE * max(float(p), 1e-12)
    return int((belief > p + tol).sum()), int((np.abs(belief - p) <= tol).sum())


def true_rank(belief: np.ndarray, goal: int) -> int:
    """1 + the number of other goals at least as likely: the pessimistic rank."""
    ahead, tied = standing(belief, goal)
    return ahead + tied


def _record(t: int, agent: str, step: str | None, bank: PolicyBank, belief: np.ndarray,
            goal: int, terms: dict[str, float] | None = None,
            considered: tuple[tuple[str, float], ...] = ()) -> TurnRecord:
    ahead, tied = standing(belief, goal)
    return TurnRecord(t, agent, step, tuple(top_k(bank, belief, 3)), ahead + tied,
                      terms or {}, considered, ahead, tied)


def human_step(ctx: Context, goal: int, rng: np.random.Generator, epsilon: float) -> Move:
    """Draw the simulated human's next step (SPEC §3)."""
    tr, ex = ctx.tracker, ctx.expander
    g = ex.bank.goals[goal]
    moves = ex.moves(tr.state, tr.done, ex.human)
    probs = np.array([g.pi(m.bit, tr.done) for m in moves])
    if not probs.sum() > 0:
        names = [ex.bank.vocab.steps[b] for b in g.enabled(tr.done)]
        raise StuckError(f"goal {g.name!r} is stuck after {[str(t) for t in tr.history]}: "
                         f"no enabled step is applicable (enabled: {names})")
    probs = probs / probs.sum()
    if epsilon > 0 and rng.random() < epsilon:
        return moves[int(rng.integers(len(moves)))]
    return moves[int(rng.choice(len(moves), p=probs))]


def run_episode(ctx: Context, policy: RobotPolicy, goal: int, rng: np.random.Generator,
                method: str = "", trial: int = 0, epsilon: float = 0.0) -> Episode:
    """Play until every step of ``goal`` is done; human first, one step per turn."""
    tr, bank = ctx.tracker, ctx.expander.bank
    g = bank.goals[goal]
    if ctx.tie_rng is None:
        ctx.tie_rng = rng.spawn(1)[0]  # spawning leaves rng's own stream untouched
    turns: list[TurnRecord] = []
    # every human turn does a new step and a step is done at most once, so this bound
    # can only be reached by a bug: it turns a would-be endless loop into an error
    limit = 2 * len(bank.vocab) + 2
    human_turn = True
    while not g.is_complete(tr.done):
        if len(turns) >= limit:
            raise StuckError(f"goal {g.name!r} did not finish within {limit} turns "
                             f"with method {method!r}")
        if human_turn:
            mv = human_step(ctx, goal, rng, epsilon)
            tr.apply(mv.agent, mv.step)
            turns.append(_record(len(turns) + 1, mv.agent, mv.step, bank, tr.belief, goal))
        else:
            dec = policy.decide(ctx, rng)
            if dec.move is not None:
                tr.apply(dec.move.agent, dec.move.step)
            turns.append(_record(len(turns) + 1, ctx.expander.robot,
                                 dec.move.step if dec.move else None, bank, tr.belief, goal,
                                 dec.terms, dec.considered))
        human_turn = not human_turn
    return Episode(g.name, method, trial, g.realized_length(tr.done), tuple(turns))
