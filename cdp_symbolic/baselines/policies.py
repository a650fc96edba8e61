"""Robot policies for the collaborative scenario: ours and the baselines (SPEC §6).

A policy sees the tracker (PDDL state, done-set, belief) through a ``Context`` and
returns a ``Decision``. Only the oracle reads the true goal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdp_symbolic.inference.cdp import History, score
from cdp_symbolic.planning.rhp import CostFn, Plan, Root, search
from cdp_symbolic.scenarios.collab import Context, Decision, RobotPolicy

__all__ = [
    "Context",
    "Decision",
    "OraclePolicy",
    "PassivePolicy",
    "RhpPolicy",
    "RobotPolicy",
    "VanillaCdpPolicy",
]


@dataclass(frozen=True, slots=True)
class RhpPolicy:
    """Receding-horizon planning with a pluggable leaf cost (ours, IGM, BD, ablations)."""

    cost: CostFn

    def decide(self, ctx: Context, rng: np.random.Generator) -> Decision:
        tr = ctx.tracker
        root = Root(tr.state, tr.done, tr.belief, tuple(t.step for t in tr.history), tr.human_done)
        plan = search(ctx.expander, root, self.cost, rng, ctx.tie_rng)
        return Decision(
            plan.move,
            dict(plan.terms, leaves=plan.leaves, ties=plan.ties),
            _considered(plan),
            plan.alternatives,
        )


def _considered(plan: Plan, k: int = 8) -> tuple[tuple[str, float], ...]:
    """The k best first moves, always including the chosen one (``cdp play``)."""
    top = plan.by_first[:k]
    if plan.move is not None and all(s != plan.move.step for s, _ in top):
        chosen = next((t for t in plan.by_first if t[0] == plan.move.step), None)
        if chosen is not None:
            top = top[: k - 1] + (chosen,)
    return top


@dataclass(frozen=True, slots=True)
class VanillaCdpPolicy:
    """History-agnostic CDP (Sec. 4.7): greedily the move with the largest M(s', {})."""

    divergence: str = "tv"

    def decide(self, ctx: Context, rng: np.random.Generator) -> Decision:
        tr, ex = ctx.tracker, ctx.expander
        moves = ex.moves(tr.state, tr.done, ex.robot)
        if not moves:
            return Decision(None, {})
        scored = [
            (score(ex.bank, tr.done | (1 << m.bit), None, self.divergence, History.AGNOSTIC), m)
            for m in moves
        ]
        best_m, best = max(scored, key=lambda t: t[0])  # first maximum: moves are name-sorted
        ranked = tuple(sorted(((m.step, -s) for s, m in scored), key=lambda t: (t[1], t[0])))
        return Decision(best, {"M": best_m}, ranked[:8])


def _next_step_of(ctx: Context, goal: int) -> Decision:
    """The most likely next step of ``goal`` that the robot can do now, else pass."""
    tr, ex = ctx.tracker, ctx.expander
    g = ex.bank.goals[goal]
    h = tr.human_done
    moves = [m for m in ex.moves(tr.state, tr.done, ex.robot) if g.pi(m.bit, tr.done, h) > 0]
    if not moves:
        return Decision(None, {"fits": 0.0})
    best = min(moves, key=lambda m: (-g.pi(m.bit, tr.done, h), m.step))
    return Decision(best, {"fits": 1.0}, tuple((m.step, -g.pi(m.bit, tr.done, h)) for m in moves))


@dataclass(frozen=True, slots=True)
class PassivePolicy:
    """Floor: the most likely goal's next step, or pass."""

    def decide(self, ctx: Context, rng: np.random.Generator) -> Decision:
        return _next_step_of(ctx, int(np.argmax(ctx.tracker.belief)))


@dataclass(frozen=True, slots=True)
class OraclePolicy:
    """Ceiling: knows the true goal and does its next step."""

    def decide(self, ctx: Context, rng: np.random.Generator) -> Decision:
        if ctx.true_goal is None:
            raise ValueError("the oracle needs the true goal")
        return _next_step_of(ctx, ctx.true_goal)
