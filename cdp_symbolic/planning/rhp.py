"""Receding-horizon planning: grow the tree, score the leaves, act, replan (Alg. 1-2).

The robot moves first at the root (the human has just acted). The chosen action is
the first robot move on the path of the cheapest leaf; ties go to the earlier leaf
in the (name-sorted) expansion order (``Ties.ORDER``) or to a seeded draw among the
tied first moves (``Ties.RANDOM``), so a search is deterministic.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cdp_symbolic.planning.tree import Expander, Move, Node, Ties


@dataclass(frozen=True, slots=True)
class Root:
    """What every leaf is scored against: the current belief b(.|H) and state."""

    state: int
    done: int
    belief: np.ndarray


CostFn = Callable[[Root, Node], tuple[float, dict[str, float]]]


@dataclass(frozen=True, slots=True)
class Plan:
    """The decision and what the planner considered (for ``cdp play``)."""

    move: Move | None
    cost: float
    terms: dict[str, float]
    by_first: tuple[tuple[str, float], ...]
    leaves: int
    ties: int = 1  # first moves tied at the best cost (1: the cost alone decided)


def search(expander: Expander, root: Root, cost: CostFn,
           rng: np.random.Generator | None = None,
           tie_rng: np.random.Generator | None = None) -> Plan:
    """Expand to ``config.depth`` plies (robot, human, robot, ...) and pick the best.

    A node whose path finishes a goal it is compatible with also yields a done-leaf
    (Expander.done_leaf): the horizon never forces a finished goal to go on. With
    ``Ties.RANDOM`` the first moves tied at the best cost are drawn from ``tie_rng``;
    ``Plan.ties`` counts them either way (1 = no tie).
    """
    depth = expander.config.depth
    n = len(expander.bank)
    start = Node(root.state, root.done, root.belief, np.ones(n))
    best: tuple[float, int, Node, dict[str, float]] | None = None
    by_first: dict[str, float] = {}
    best_of: dict[str, tuple[float, Node, dict[str, float]]] = {}
    leaves = 0
    # (node, ply, fresh): a node passed on by a robot with nothing to do is not fresh
    stack: list[tuple[Node, int, bool]] = [(start, 0, True)]
    while stack:
        node, ply, fresh = stack.pop()
        if ply < depth:
            end = expander.done_leaf(node, ply) if fresh else None
            robot_turn = ply % 2 == 0
            moves = expander.robot_moves(node) if robot_turn else expander.human_moves(node, rng)
            pending = [(expander.child(node, m), ply + 1, True) for m in moves]
            if not pending and robot_turn and ply + 1 < depth:
                pending = [(node, ply + 1, False)]  # the robot has nothing to do: it passes
            if end is not None:
                pending.insert(0, (end, depth, False))
            if pending:
                stack.extend(reversed(pending))
                if len(pending) > 1 or end is None:
                    continue
                # only the done-leaf: this node is a leaf as well; score it, then that
        if not node.path:
            continue
        j, terms = cost(root, node)
        if not np.isfinite(j):
            raise ValueError(f"cost is not finite for path {[m.step for m in node.path]}")
        leaves += 1
        first = _root_move(node, expander.robot)
        if first is not None:
            by_first[first.step] = min(by_first.get(first.step, np.inf), j)
            if first.step not in best_of or j < best_of[first.step][0]:
                best_of[first.step] = (j, node, terms)
        if best is None or j < best[0]:
            best = (j, leaves, node, terms)
    if best is None:
        return Plan(None, 0.0, {}, (), 0)
    j, _, node, terms = best
    first = _root_move(node, expander.robot)
    tied = sorted(s for s, v in by_first.items() if v - j <= 1e-12 * max(1.0, abs(j)))
    if (first is not None and len(tied) > 1 and expander.config.ties is Ties.RANDOM
            and tie_rng is not None):
        pick = tied[int(tie_rng.integers(len(tied)))]
        j, node, terms = best_of[pick]
        first = _root_move(node, expander.robot)
    ranked = tuple(sorted(by_first.items(), key=lambda t: (t[1], t[0])))
    return Plan(first, j, terms, ranked, leaves, max(1, len(tied)) if first else 1)


def _root_move(node: Node, robot: str) -> Move | None:
    """The robot's move at the root on this path (None: it passed)."""
    return node.path[0] if node.path and node.path[0].agent == robot else None
