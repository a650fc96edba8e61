"""Receding-horizon planning: grow the tree, score the leaves, act, replan (Alg. 1-2).

The robot moves first at the root (the human has just acted). The chosen action is
the first robot move on the path of the cheapest leaf; ties go to the earlier leaf
in the (name-sorted) expansion order, so a search is deterministic.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cdp_symbolic.planning.tree import Expander, Move, Node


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


def search(expander: Expander, root: Root, cost: CostFn,
           rng: np.random.Generator | None = None) -> Plan:
    """Expand to ``config.depth`` plies (robot, human, robot, ...) and pick the best."""
    depth = expander.config.depth
    n = len(expander.bank)
    start = Node(root.state, root.done, root.belief, np.ones(n))
    best: tuple[float, int, Node, dict[str, float]] | None = None
    by_first: dict[str, float] = {}
    leaves = 0
    stack: list[tuple[Node, int]] = [(start, 0)]
    while stack:
        node, ply = stack.pop()
        children: list[Node] = []
        if ply < depth:
            robot_turn = ply % 2 == 0
            moves = expander.robot_moves(node) if robot_turn else expander.human_moves(node, rng)
            children = [expander.child(node, m) for m in moves]
            if not children and robot_turn and ply + 1 < depth:
                stack.append((node, ply + 1))  # the robot has nothing to do: it passes
                continue
        if children:
            stack.extend((c, ply + 1) for c in reversed(children))
            continue
        if not node.path:
            continue
        j, terms = cost(root, node)
        if not np.isfinite(j):
            raise ValueError(f"cost is not finite for path {[m.step for m in node.path]}")
        leaves += 1
        first = _root_move(node, expander.robot)
        if first is not None:
            by_first[first.step] = min(by_first.get(first.step, np.inf), j)
        if best is None or j < best[0]:
            best = (j, leaves, node, terms)
    if best is None:
        return Plan(None, 0.0, {}, (), 0)
    j, _, node, terms = best
    first = _root_move(node, expander.robot)
    ranked = tuple(sorted(by_first.items(), key=lambda t: (t[1], t[0])))
    return Plan(first, j, terms, ranked, leaves)


def _root_move(node: Node, robot: str) -> Move | None:
    """The robot's move at the root on this path (None: it passed)."""
    return node.path[0] if node.path and node.path[0].agent == robot else None
