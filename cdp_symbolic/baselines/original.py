"""Baselines ported from their original code, in turns (issue 15, docs/methods.md).

- ``BdOriginalPolicy``: Bayesian Delegation after gym-cooking's ``BayesianDelegator``
  (Wu et al. 2021): a Boltzmann-rational likelihood (softmax with beta = 1.3 over
  the human's applicable steps, on the negative cost-to-go of each goal), a
  "spatial" prior inversely proportional to each goal's lower-bound cost, a
  multiplicative update, and a depth-2 plan that commits to the most probable goal.
- ``IgmOriginalPolicy``: active information gathering after Sadigh et al. 2016
  (``driving-belief``'s ``BeliefOptimizerCar``): the robot maximises
  ``100 * (expected entropy reduction over the human's replies) + task reward``,
  by expectimax over the human's replies (their nested optimisation, in turns).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cdp_symbolic.baselines.policies import _considered
from cdp_symbolic.planning.costs import DelegationCost, entropy, path_progress
from cdp_symbolic.planning.rhp import Root, search
from cdp_symbolic.planning.tree import Expander, Move, Node, Ties
from cdp_symbolic.scenarios.collab import Context, Decision

BD_BETA = 1.3  # gym-cooking main.py: --beta default 1.3
IGM_EXPLORE = 100.0  # driving-belief world.py: 100.*entropy(traj_h) + obj0
IGM_EXPLOIT = 1.0


def bd_prior(ex: Expander, done: int) -> np.ndarray:
    """gym-cooking's "spatial" prior: each allocation weighted by 1 / its lower-bound
    cost (here: the goal's remaining steps), then normalised."""
    rem = np.array([max(g.remaining(done), 1) for g in ex.bank.goals], float)
    w = 1.0 / rem
    return w / w.sum()


def bd_likelihood(
    ex: Expander,
    state: int,
    done: int,
    bit: int,
    beta: float = BD_BETA,
    human: int | None = None,
) -> np.ndarray:
    """P_g(a | s) = softmax_a(-beta Q_g(s, a)) over the human's applicable steps, at the
    step taken. Q_g(s, a) = 1 + (g's remaining steps after a); a step counts as
    progress only if g's network allows it now, so P_g(a) ∝ exp(beta [a enabled in g]).
    Their form, softmax(beta (Q_taken - Q_a)) at the taken action, needs only the
    differences Q_taken - Q_a = [a enabled] - [taken enabled] (the remaining count
    cancels exactly). ``human``: the steps of ``done`` that the human did."""
    moves = ex.moves(state, done, ex.human)
    out = np.empty(len(ex.bank))
    for i, g in enumerate(ex.bank.goals):
        en = set(g.enabled(done, human))
        e = np.array([1.0 if m.bit in en else 0.0 for m in moves])
        e_taken = 1.0 if bit in en else 0.0
        z = np.exp(beta * (e - e_taken)).sum()
        out[i] = 1.0 / z if z > 0 else 0.0
    return out


@dataclass(frozen=True, slots=True)
class BdOriginalPolicy:
    """Bayesian Delegation, turn-based port (see the module docstring)."""

    beta: float = BD_BETA
    # belief after the first k turns of the current history (replayed incrementally)
    memo: dict = field(default_factory=dict, compare=False, repr=False)

    def belief(self, ctx: Context) -> np.ndarray:
        """The delegator's own belief after the joint history, updated on the human's
        steps only, replayed from where the last call stopped."""
        tr, ex = ctx.tracker, ctx.expander
        hist = [(t.agent, t.step) for t in tr.history]
        task, idx = ex.task, ex.bank.vocab.index
        start = ([], task.init, 0, 0, bd_prior(ex, 0))
        seen, state, done, mine, b = self.memo.get("at", start)
        if hist[: len(seen)] != seen:
            seen, state, done, mine, b = start
        for agent, step in hist[len(seen) :]:
            bit = idx[step]
            if agent == ex.human:
                post = b * bd_likelihood(ex, state, done, bit, self.beta, mine)
                z = post.sum()
                b = post / z if z > 0 else b
                mine |= 1 << bit
            state = task.successor(state, task.step_action(agent, step))
            done |= 1 << bit
        self.memo["at"] = (hist, state, done, mine, b)
        return b

    def decide(self, ctx: Context, rng: np.random.Generator) -> Decision:
        tr, ex = ctx.tracker, ctx.expander
        b = self.belief(ctx)
        root = Root(tr.state, tr.done, b, tuple(t.step for t in tr.history), tr.human_done)
        plan = search(ex, root, DelegationCost(ex.bank), rng, ctx.tie_rng)
        terms = dict(plan.terms, leaves=plan.leaves, ties=plan.ties, b_map=float(b.max()))
        return Decision(plan.move, terms, _considered(plan), plan.alternatives)


@dataclass(frozen=True, slots=True)
class IgmOriginalPolicy:
    """Active information gathering (Sadigh et al. 2016) by expectimax, in turns.

    V(leaf) = explore * (H(b_root) - H(b_leaf)) + exploit * R(F), R = robot steps of
    F that are progress on the root's MAP goal (``path_progress``: never a step of a
    choice alternative the done steps ruled out) minus the others; human plies average over the
    expanded replies weighted by the belief mixture; a goal that F finishes takes its
    virtual done move with its belief mass."""

    explore: float = IGM_EXPLORE
    exploit: float = IGM_EXPLOIT

    def decide(self, ctx: Context, rng: np.random.Generator) -> Decision:
        tr, ex = ctx.tracker, ctx.expander
        hist = tuple(t.step for t in tr.history)
        start = Node(tr.state, tr.done, tr.belief, np.ones(len(ex.bank)), human=tr.human_done)
        h0 = entropy(tr.belief)
        goal = ex.bank.goals[int(np.argmax(tr.belief))]
        moves = ex.robot_moves(start, hist)
        if not moves:
            return Decision(None, {})
        vals = [self._value(ex, ex.child(start, m), 1, h0, goal, rng, hist) for m in moves]
        best = max(vals)
        tied = [i for i, v in enumerate(vals) if best - v <= 1e-12 * max(1.0, abs(best))]
        pick = tied[0]
        if len(tied) > 1 and ex.config.ties is Ties.RANDOM and ctx.tie_rng is not None:
            pick = tied[int(ctx.tie_rng.integers(len(tied)))]
        ranked = tuple(
            sorted(
                ((m.step, -v) for m, v in zip(moves, vals, strict=True)), key=lambda t: (t[1], t[0])
            )
        )
        shown = ranked[:8]
        if all(st != moves[pick].step for st, _ in shown):
            shown = shown[:7] + ((moves[pick].step, -vals[pick]),)
        return Decision(moves[pick], {"V": vals[pick], "J": -vals[pick], "ties": len(tied)}, shown)

    def _leaf(self, node: Node, h0: float, goal, robot: str) -> float:
        fit, off = path_progress(goal, node, robot)  # a ruled-out choice step is off
        if node.tail and goal.is_complete(node.done):
            fit += sum(1 for a in node.tail if a == robot)
        return self.explore * (h0 - entropy(node.belief)) + self.exploit * (fit - off)

    def _value(
        self,
        ex: Expander,
        node: Node,
        ply: int,
        h0: float,
        goal,
        rng: np.random.Generator,
        hist: tuple[str, ...],
    ) -> float:
        """The expectimax value of ``node``; ``hist``: the real history's steps."""
        depth = ex.config.depth
        if ply >= depth:
            return self._leaf(node, h0, goal, ex.robot)
        end = ex.done_leaf(node, ply)
        v_end, p_end = 0.0, 0.0
        if end is not None:
            fin = ex.unfinished(node.done) == 0
            p_end = float(node.belief[fin].sum())
            v_end = self._leaf(end, h0, goal, ex.robot)
            if p_end >= 1.0 - 1e-12:
                return v_end
            keep = node.belief * ex.unfinished(node.done)
            node = Node(
                node.state, node.done, keep / keep.sum(), node.lik, node.path, human=node.human
            )
        if ply % 2 == 0:
            kids = [ex.child(node, m) for m in ex.robot_moves(node, hist)]
            if kids:
                v = max(self._value(ex, k, ply + 1, h0, goal, rng, hist) for k in kids)
            else:
                v = self._value(ex, node, ply + 1, h0, goal, rng, hist)
        else:
            replies: list[Move] = ex.human_moves(node, rng, hist)
            if not replies:
                v = self._leaf(node, h0, goal, ex.robot)
            else:
                w = ex.mixture(replies, node.done, node.belief, human=node.human)
                w = w / w.sum() if w.sum() > 0 else np.full(len(replies), 1 / len(replies))
                v = float(
                    sum(
                        wi * self._value(ex, ex.child(node, m), ply + 1, h0, goal, rng, hist)
                        for wi, m in zip(w, replies, strict=True)
                    )
                )
        return p_end * v_end + (1.0 - p_end) * v
