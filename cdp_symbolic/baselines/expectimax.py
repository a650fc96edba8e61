"""The expectimax robot policy (issue 16): replan every turn with
:class:`cdp_symbolic.planning.expectimax.Expectimax` and take the first move of least
value. It lives with the other policies, above the planner and the episode loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdp_symbolic.planning.expectimax import TIE, ExpectConfig, Expectimax
from cdp_symbolic.planning.tree import Ties
from cdp_symbolic.scenarios.collab import Context, Decision


@dataclass(frozen=True, slots=True)
class ExpectimaxPolicy:
    """The robot policy: replan every turn, take the first move of least value."""

    config: ExpectConfig = ExpectConfig()

    def decide(self, ctx: Context, rng: np.random.Generator) -> Decision:
        tr, ex = ctx.tracker, ctx.expander
        search = Expectimax(ex, self.config, tr.epsilon, tuple(t.step for t in tr.history))
        scored = search.first_moves(tr.state, tr.done, tr.belief, tr.human_done)
        if not scored:
            return Decision(None, {"nodes": 0.0})
        lam = self.config.lam
        vals = [v.total(lam) for _, v in scored]
        best = min(vals)
        tied = [i for i, v in enumerate(vals) if v - best <= TIE * max(1.0, abs(best))]
        pick = tied[0]  # candidate order: the width rule's ranking, then the name
        if len(tied) > 1 and ex.config.ties is Ties.RANDOM and ctx.tie_rng is not None:
            pick = tied[int(ctx.tie_rng.integers(len(tied)))]
        move, v = scored[pick]
        ranked = sorted(
            ((m.step, float(val)) for (m, _), val in zip(scored, vals, strict=True)),
            key=lambda t: (t[1], t[0]),
        )
        shown = tuple(ranked[:8])
        if all(s != move.step for s, _ in shown):
            shown = shown[:7] + ((move.step, float(vals[pick])),)
        terms = {
            "J": float(vals[pick]),
            "waste": float(v.waste),
            "info": float(v.info),
            "pruned": float(v.pruned),
            "pruned_max": float(max(x.pruned for _, x in scored)),
            "ties": float(len(tied)),
            "nodes": float(search.nodes),
        }
        return Decision(move, terms, shown)
