"""Hypothesis strategies: random CC-HTNs over a small step alphabet."""

from __future__ import annotations

from hypothesis import strategies as st

from cdp_symbolic.htn.model import Node, NodeKind


@st.composite
def networks(draw, max_steps: int = 6, choice: bool = True, noninterleave: bool = True):
    """A random CC-HTN whose steps are distinct ``(s0)``, ``(s1)``, ... ."""
    counter = iter(range(10_000))

    def build(budget: int, depth: int) -> Node:
        if budget <= 1 or depth >= 3 or draw(st.integers(0, 3)) == 0:
            return Node(NodeKind.STEP, step=f"(s{next(counter)})")
        kinds = [NodeKind.CHAIN, NodeKind.CLIQUE] + ([NodeKind.CHOICE] if choice else [])
        kind = draw(st.sampled_from(kinds))
        k = draw(st.integers(1, min(3, budget)))
        sizes = [budget // k] * k
        kids = tuple(build(max(1, s), depth + 1) for s in sizes)
        inter = True
        if kind is NodeKind.CLIQUE and noninterleave:
            inter = draw(st.booleans())
        return Node(kind, children=kids, interleave=inter)

    return build(draw(st.integers(1, max_steps)), 0)
