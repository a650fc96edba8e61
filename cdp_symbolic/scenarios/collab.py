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
    # the cost terms of each first move's best leaf, where the planner has them (RHP);
    # read by a live session's reasons, never written to an episode
    alternatives: dict[str, dict[str, float]] = field(default_factory=dict)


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


def completable(goal: GoalBank, done: int, human: int | None = None) -> bool:
    """g can still be completed from ``done`` and has a step left: ``C_g(D) > 0`` (its
    remaining tree absorbs what is done) and g is not complete already. ``human``: the
    steps of ``done`` that the human did (``Tracker.human_done``; None: not known, read
    as ``GoalBank._key`` says)."""
    return goal.count(done, human) > 0 and not goal.is_complete(done)


def switch_targets(
    bank: PolicyBank, current: int, done: int, human: int | None = None
) -> list[int]:
    """The goals a switching human may take up at ``done``: every other completable one
    (``human`` as in :func:`completable`)."""
    return [g for g in range(len(bank)) if g != current and completable(bank.goals[g], done, human)]


def human_step(ctx: Context, goal: int, rng: np.random.Generator, epsilon: float) -> Move:
    """Draw the simulated human's next step (SPEC §3)."""
    tr, ex = ctx.tracker, ctx.expander
    g = ex.bank.goals[goal]
    moves = ex.moves(tr.state, tr.done, ex.human)
    probs = np.array([g.pi(m.bit, tr.done, tr.human_done) for m in moves])
    if not probs.sum() > 0:
        names = [ex.bank.vocab.steps[b] for b in g.enabled(tr.done, tr.human_done)]
        raise StuckError(
            f"goal {g.name!r} is stuck after {[str(t) for t in tr.history]}: "
            f"no enabled step is applicable (enabled: {names})"
        )
    probs = probs / probs.sum()
    if epsilon > 0 and rng.random() < epsilon:
        return moves[int(rng.integers(len(moves)))]
    return moves[int(rng.choice(len(moves), p=probs))]


class Play:
    """One collaborative episode in progress: the single turn loop behind
    :func:`run_episode`, ``cdp eval``, ``cdp play`` and a live ``session.CollabSession``.

    ``goal`` is the simulated (or assigned) human's goal; None: unknown (a live human),
    then the episode ends when a goal the belief allows is complete. A simulated human
    draws its steps (:meth:`human_draw`), a live one is told (:meth:`apply`); the robot's
    decision (:meth:`decide`) is drawn once per turn and kept until a step is applied,
    so asking twice consumes no randomness twice. The random streams are spawned from
    ``rng`` exactly as before this class existed: the tie stream first, then (when the
    human may switch) the switch stream; human draws and the robot's own draws share
    ``rng`` in turn order.
    """

    def __init__(
        self,
        ctx: Context,
        policy: RobotPolicy,
        goal: int | None,
        rng: np.random.Generator,
        method: str = "",
        trial: int = 0,
        epsilon: float = 0.0,
        switching: Switching | None = None,
    ) -> None:
        self.ctx, self.policy, self.goal, self.rng = ctx, policy, goal, rng
        self.method, self.trial, self.epsilon = method, trial, epsilon
        self.bank = ctx.expander.bank
        if ctx.tie_rng is None:
            ctx.tie_rng = rng.spawn(1)[0]  # spawning leaves rng's own stream untouched
        self.switching = switching if switching is not None and switching.active else None
        self.switch_rng = rng.spawn(1)[0] if self.switching is not None else None
        self.switches: list[Switch] = []
        # (t, agent, step, belief after the turn, terms, considered): ranked against the
        # final goal once the episode is over
        self.raw: list[
            tuple[
                int,
                str,
                str | None,
                np.ndarray,
                dict[str, float] | None,
                tuple[tuple[str, float], ...],
            ]
        ] = []
        self.robot_bits: list[tuple[int, int | None]] = []
        # every human turn does a new step and a step is done at most once, so this bound
        # can only be reached by a bug: it turns a would-be endless loop into an error
        self.limit = 2 * len(self.bank.vocab) + 2
        self.human_next = True
        self.human_turns = 0
        self.pending: Decision | None = None

    @property
    def human(self) -> str:
        return self.ctx.expander.human

    @property
    def robot(self) -> str:
        return self.ctx.expander.robot

    def target(self) -> int | None:
        """The goal the episode is measured against: the human's, else (unknown) the
        most likely complete goal, else the most likely goal."""
        if self.goal is not None:
            return self.goal
        tr = self.ctx.tracker
        done = self.complete_goals()
        pool = done or list(range(len(self.bank)))
        return min(pool, key=lambda i: (-tr.belief[i], i))

    def complete_goals(self) -> list[int]:
        """Goals the belief allows that are complete now."""
        tr = self.ctx.tracker
        return [
            i for i, g in enumerate(self.bank.goals) if tr.belief[i] > 0 and g.is_complete(tr.done)
        ]

    @property
    def complete(self) -> bool:
        if self.goal is not None:
            return self.bank.goals[self.goal].is_complete(self.ctx.tracker.done)
        return bool(self.complete_goals())

    def _check_limit(self) -> None:
        if len(self.raw) >= self.limit:
            name = self.bank.names[self.goal] if self.goal is not None else "(unknown)"
            raise StuckError(
                f"goal {name!r} did not finish within {self.limit} "
                f"turns with method {self.method!r}"
            )

    def human_draw(self) -> Move:
        """The simulated human's next step (a switch of goal first, if one is drawn);
        the caller applies it with :meth:`apply`."""
        if self.goal is None:
            raise ValueError("a simulated human needs a goal")
        self._check_limit()
        self.human_turns += 1
        k, sw, bank, tr = self.human_turns, self.switching, self.bank, self.ctx.tracker
        if (
            sw is not None
            and self.switch_rng is not None
            and len(self.switches) < sw.max_switches
            and (k == sw.at or (sw.prob > 0 and self.switch_rng.random() < sw.prob))
        ):
            others = switch_targets(bank, self.goal, tr.done, tr.human_done)
            if others:
                new = others[randbelow(self.switch_rng, len(others))]
                self.switches.append(
                    Switch(len(self.raw) + 1, k, bank.names[new], bank.names[self.goal])
                )
                self.goal = new
                self.ctx.true_goal = new  # the oracle follows the human's current goal
        return human_step(self.ctx, self.goal, self.rng, self.epsilon)

    def decide(self) -> Decision:
        """The robot's decision for the current state (drawn once, then kept)."""
        if self.pending is None:
            self._check_limit()
            self.pending = self.policy.decide(self.ctx, self.rng)
        return self.pending

    def apply(self, agent: str, step: str | None, decision: Decision | None = None) -> None:
        """Do one turn (the tracker validates the step; ``None``: the robot passes) and
        record it with the decision's terms (the robot's)."""
        tr = self.ctx.tracker
        if step is not None:
            tr.apply(agent, step)
        if agent == self.robot:
            if step is not None:
                self.robot_bits.append((len(self.raw) + 1, self.bank.vocab.index.get(step)))
            d = decision or Decision(None, {})
            self.raw.append(
                (len(self.raw) + 1, agent, step, tr.belief.copy(), d.terms, d.considered)
            )
        else:
            self.raw.append((len(self.raw) + 1, agent, step, tr.belief.copy(), None, ()))
        self.pending = None
        self.human_next = not self.human_next

    def human_turn(self) -> Move:
        """A simulated human's turn: draw, apply, return the move."""
        mv = self.human_draw()
        self.apply(mv.agent, mv.step)
        return mv

    def robot_turn(self) -> Decision:
        """The robot's turn: decide, apply, return the decision."""
        dec = self.decide()
        self.apply(self.robot, dec.move.step if dec.move else None, dec)
        return dec

    def episode(self) -> Episode:
        """The episode so far, every turn ranked against :meth:`target`."""
        bank, tr = self.bank, self.ctx.tracker
        goal = self.target()
        assert goal is not None
        g = bank.goals[goal]
        turns = tuple(
            _record(t, a, s, bank, b, goal, terms, c) for t, a, s, b, terms, c in self.raw
        )
        off = tuple(t for t, bit in self.robot_bits if bit is None or not (g.mask >> bit) & 1)
        return Episode(
            g.name,
            self.method,
            self.trial,
            g.realized_length(tr.done),
            turns,
            tuple(self.switches),
            off,
            self.human,
        )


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
    play = Play(ctx, policy, goal, rng, method, trial, epsilon, switching)
    while not play.complete:
        if play.human_next:
            play.human_turn()
        else:
            play.robot_turn()
    return play.episode()
