"""Collaborative turn-taking episodes (Sec. 4.3, SPEC §3 and §8).

The simulated human holds a true goal and follows its CC-HTN: at done-set D it
takes s with probability pi_g(s | D) among the enabled steps that are applicable in
the PDDL state (optionally mixed with epsilon-uniform noise). The human moves first;
the robot plans on its turn. The episode ends when every step of the goal is done.

A human who changes their mind (SPEC §11, docs/switching.md): with :class:`Switching`
``prob`` p, at each of its turns (while it switched fewer than ``max_switches`` times)
it switches with probability p to a goal drawn uniformly from the other goals that
can still be completed (:func:`switch_targets`, the rule of ``cdp dataset
--switch-prob``); ``at`` K switches at its K-th turn. Those draws come from a stream
spawned off the episode's generator, so the human's step draws are unchanged. The
episode ends when the *final* goal is complete and is measured against it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from cdp_symbolic.errors import CdpError
from cdp_symbolic.inference.belief import top_k
from cdp_symbolic.inference.tracker import Tracker
from cdp_symbolic.planning.tree import Expander
from cdp_symbolic.policies.bank import GoalBank, PolicyBank
from cdp_symbolic.policies.moves import Move
from cdp_symbolic.policies.sampling import randbelow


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
        return {
            "t": self.t,
            "agent": self.agent,
            "step": self.step,
            "top3": [[g, round(p, 6)] for g, p in self.top3],
            "rank": self.rank,
            "terms": {k: round(float(v), 6) for k, v in self.terms.items()},
            "considered": [[s, round(float(v), 6)] for s, v in self.considered],
            "ahead": self.rank - 1 if self.ahead is None else self.ahead,
            "tied": self.tied,
        }


@dataclass(frozen=True, slots=True)
class Switching:
    """The simulated human's goal changes: a per-turn probability ``prob``, or a
    deterministic switch at its ``at``-th turn (1-based), at most ``max_switches``."""

    prob: float = 0.0
    at: int | None = None
    max_switches: int = 1

    @property
    def active(self) -> bool:
        return (self.prob > 0 or self.at is not None) and self.max_switches > 0


@dataclass(frozen=True, slots=True)
class Switch:
    """The human took up ``goal`` (leaving ``previous``) just before joint turn ``t``,
    its ``human_turn``-th turn."""

    t: int
    human_turn: int
    goal: str
    previous: str

    def to_json(self) -> dict[str, Any]:
        return {
            "t": self.t,
            "human_turn": self.human_turn,
            "goal": self.goal,
            "previous": self.previous,
        }


@dataclass(frozen=True, slots=True)
class Episode:
    """One episode; ``goal`` is the human's final goal, and every turn's rank is
    measured against it."""

    goal: str
    method: str
    trial: int
    goal_steps: int
    turns: tuple[TurnRecord, ...]
    switches: tuple[Switch, ...] = ()
    # joint turns whose robot step is outside the final goal
    robot_off_goal: tuple[int, ...] = ()
    human: str = "human"

    @property
    def steps_taken(self) -> int:
        return sum(1 for t in self.turns if t.step is not None)

    @property
    def tie_decisions(self) -> int:
        """Robot turns at which two or more first moves tied for the best cost, so the
        tie rule (candidate order or a seeded draw) decided."""
        return sum(1 for t in self.turns if t.terms.get("ties", 1) >= 2)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "goal": self.goal,
            "method": self.method,
            "trial": self.trial,
            "goal_steps": self.goal_steps,
            "steps_taken": self.steps_taken,
            "tie_decisions": self.tie_decisions,
        }
        if self.switches:  # only then: an episode without a switch keeps its old bytes
            out["start_goal"] = self.switches[0].previous
            out["switches"] = [w.to_json() for w in self.switches]
            out["robot_off_goal"] = list(self.robot_off_goal)
        out["turns"] = [t.to_json() for t in self.turns]
        return out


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


def _record(
    t: int,
    agent: str,
    step: str | None,
    bank: PolicyBank,
    belief: np.ndarray,
    goal: int,
    terms: dict[str, float] | None = None,
    considered: tuple[tuple[str, float], ...] = (),
) -> TurnRecord:
    ahead, tied = standing(belief, goal)
    return TurnRecord(
        t,
        agent,
        step,
        tuple(top_k(bank, belief, 3)),
        ahead + tied,
        terms or {},
        considered,
        ahead,
        tied,
    )


def completable(goal: GoalBank, done: int) -> bool:
    """g can still be completed from ``done`` and has a step left: ``C_g(D) > 0`` (its
    remaining tree absorbs what is done) and g is not complete already."""
    return goal.count(done) > 0 and not goal.is_complete(done)


def switch_targets(bank: PolicyBank, current: int, done: int) -> list[int]:
    """The goals a switching human may take up at ``done``: every other completable one."""
    return [g for g in range(len(bank)) if g != current and completable(bank.goals[g], done)]


def human_step(ctx: Context, goal: int, rng: np.random.Generator, epsilon: float) -> Move:
    """Draw the simulated human's next step (SPEC §3)."""
    tr, ex = ctx.tracker, ctx.expander
    g = ex.bank.goals[goal]
    moves = ex.moves(tr.state, tr.done, ex.human)
    probs = np.array([g.pi(m.bit, tr.done) for m in moves])
    if not probs.sum() > 0:
        names = [ex.bank.vocab.steps[b] for b in g.enabled(tr.done)]
        raise StuckError(
            f"goal {g.name!r} is stuck after {[str(t) for t in tr.history]}: "
            f"no enabled step is applicable (enabled: {names})"
        )
    probs = probs / probs.sum()
    if epsilon > 0 and rng.random() < epsilon:
        return moves[int(rng.integers(len(moves)))]
    return moves[int(rng.choice(len(moves), p=probs))]


def run_episode(
    ctx: Context,
    policy: RobotPolicy,
    goal: int,
    rng: np.random.Generator,
    method: str = "",
    trial: int = 0,
    epsilon: float = 0.0,
    switching: Switching | None = None,
) -> Episode:
    """Play until every step of the human's (final) goal is done; human first, one step
    per turn. ``switching``: the human may change goal (see the module docstring)."""
    tr, bank = ctx.tracker, ctx.expander.bank
    if ctx.tie_rng is None:
        ctx.tie_rng = rng.spawn(1)[0]  # spawning leaves rng's own stream untouched
    sw = switching if switching is not None and switching.active else None
    switch_rng = rng.spawn(1)[0] if sw is not None else None
    switches: list[Switch] = []
    # (t, agent, step, belief after the turn, terms, considered): ranked against the
    # final goal once the episode is over
    raw: list[
        tuple[
            int, str, str | None, np.ndarray, dict[str, float] | None, tuple[tuple[str, float], ...]
        ]
    ] = []
    robot_bits: list[tuple[int, int | None]] = []
    # every human turn does a new step and a step is done at most once, so this bound
    # can only be reached by a bug: it turns a would-be endless loop into an error
    limit = 2 * len(bank.vocab) + 2
    human_turn, k = True, 0
    while not bank.goals[goal].is_complete(tr.done):
        if len(raw) >= limit:
            raise StuckError(
                f"goal {bank.goals[goal].name!r} did not finish within {limit} "
                f"turns with method {method!r}"
            )
        if human_turn:
            k += 1
            if (
                sw is not None
                and switch_rng is not None
                and len(switches) < sw.max_switches
                and (k == sw.at or (sw.prob > 0 and switch_rng.random() < sw.prob))
            ):
                others = switch_targets(bank, goal, tr.done)
                if others:
                    new = others[randbelow(switch_rng, len(others))]
                    switches.append(Switch(len(raw) + 1, k, bank.names[new], bank.names[goal]))
                    goal = new
                    ctx.true_goal = new  # the oracle follows the human's current goal
            mv = human_step(ctx, goal, rng, epsilon)
            tr.apply(mv.agent, mv.step)
            raw.append((len(raw) + 1, mv.agent, mv.step, tr.belief.copy(), None, ()))
        else:
            dec = policy.decide(ctx, rng)
            if dec.move is not None:
                tr.apply(dec.move.agent, dec.move.step)
                robot_bits.append((len(raw) + 1, dec.move.bit))
            raw.append(
                (
                    len(raw) + 1,
                    ctx.expander.robot,
                    dec.move.step if dec.move else None,
                    tr.belief.copy(),
                    dec.terms,
                    dec.considered,
                )
            )
        human_turn = not human_turn
    g = bank.goals[goal]
    turns = tuple(_record(t, a, s, bank, b, goal, terms, c) for t, a, s, b, terms, c in raw)
    off = tuple(t for t, bit in robot_bits if bit is None or not (g.mask >> bit) & 1)
    return Episode(
        g.name,
        method,
        trial,
        g.realized_length(tr.done),
        turns,
        tuple(switches),
        off,
        ctx.expander.human,
    )
