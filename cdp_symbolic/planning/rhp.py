"""Receding-horizon planning: grow the tree, score the leaves, act, replan (Alg. 1-2).

The robot moves first at the root (the human has just acted). The chosen action is
the first robot move on the path of the cheapest leaf; ties go to the earlier leaf
in the expansion order (``Ties.ORDER``; robot candidates by probability, then
goals sharing the step, then name, whatever their number) or to a seeded draw among the
tied first moves (``Ties.RANDOM``), so a search is deterministic.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cdp_symbolic.planning.tree import Expander, Move, Node, Ties


@dataclass(frozen=True, slots=True)
class Root:
    """What every leaf is scored against: the current belief b(.|H) and state; and the
    real joint history's steps, the n-gram models' context; ``human``: the steps of
    ``done`` that the human did (``Tracker.human_done``; None: not known)."""

    state: int
    done: int
    belief: np.ndarray
    history: tuple[str, ...] = ()
    human: int | None = None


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
    # the terms of each first move's best leaf (a live session's reasons)
    alternatives: dict[str, dict[str, float]] = field(default_factory=dict)


def search(
    expander: Expander,
    root: Root,
    cost: CostFn,
    rng: np.random.Generator | None = None,
    tie_rng: np.random.Generator | None = None,
) -> Plan:
    """Expand to ``config.depth`` plies (robot, human, robot, ...) and pick the best.

    A node whose path finishes a goal it is compatible with also yields a done-leaf
    (Expander.done_leaf): the horizon never forces a finished goal to go on. With
    ``Ties.RANDOM`` the first moves tied at the best cost are drawn from ``tie_rng``;
    ``Plan.ties`` counts them either way (1 = no tie).
    """
    depth = expander.config.depth
    n = len(expander.bank)
    start = Node(root.state, root.done, root.belief, np.ones(n), human=root.human)
    best: tuple[float, int, Node, dict[str, float]] | None = None
    by_first: dict[str, float] = {}
    best_of: dict[str, tuple[float, Node, dict[str, float]]] = {}
    leaves = 0
    robot = expander.robot
    hist = root.history
    # costs that never read a leaf's belief let the last ply skip its update
    leaf_belief = getattr(cost, "uses_leaf_belief", True)

    def score(node: Node) -> None:
        nonlocal best, leaves
        if not node.path:
            return
        j, terms = cost(root, node)
        if not np.isfinite(j):
            raise ValueError(f"cost is not finite for path {[m.step for m in node.path]}")
        leaves += 1
        first = node.path[0]
        if first.agent == robot:
            step = first.step
            got = best_of.get(step)
            if got is None or j < got[0]:
                best_of[step] = (j, node, terms)
                by_first[step] = j
        if best is None or j < best[0]:
            best = (j, leaves, node, terms)

    # a cost that depends on F only through P_g(F) scores every leaf below an impossible
    # node (P_g(F) = 0 for every goal) alike: score one, count the rest
    flat = getattr(cost, "constant_when_impossible", False)
    counts: dict[tuple[int, int, bytes, int, int | None], int] = {}

    def count(node: Node, ply: int) -> int:
        """The leaves below ``node``, expanded exactly as the loop below would."""
        if ply >= depth:
            return 1 if node.path else 0
        key = (node.state, node.done, node.belief.tobytes(), ply, expander.who(node.human))
        got = counts.get(key)
        if got is not None:
            return got
        robot_turn = ply % 2 == 0
        moves = (
            expander.robot_moves(node, hist)
            if robot_turn
            else expander.human_moves(node, rng, hist)
        )
        if ply + 1 == depth or (not moves and not robot_turn):
            got = len(moves) if moves else (1 if node.path else 0)
        elif not moves:
            got = count(node, ply + 1)
        else:
            got = sum(count(expander.child(node, m), ply + 1) for m in moves)
        counts[key] = got
        return got

    # (node, ply, fresh): a node passed on by a robot with nothing to do is not fresh
    stack: list[tuple[Node, int, bool]] = [(start, 0, True)]
    while stack:
        node, ply, fresh = stack.pop()
        if ply >= depth:
            score(node)
            continue
        if flat and node.path and not node.lik.any():
            k = count(node, ply)
            if k:
                score(node)
                leaves += k - 1
            continue
        end = expander.done_leaf(node, ply) if fresh else None
        robot_turn = ply % 2 == 0
        moves = (
            expander.robot_moves(node, hist)
            if robot_turn
            else expander.human_moves(node, rng, hist)
        )
        if ply + 1 == depth:  # the children are leaves: score them in order, at once
            if moves:
                if end is not None:
                    score(end)
                for m in moves:
                    score(expander.child(node, m, leaf_belief))
            else:  # this node is a leaf as well; score it, then its done-leaf
                score(node)
                if end is not None:
                    score(end)
            continue
        if not moves and not robot_turn:  # no human reply: a leaf, then its done-leaf
            score(node)
            if end is not None:
                score(end)
            continue
        pending = [(expander.child(node, m), ply + 1, True) for m in moves]
        if not pending:
            pending = [(node, ply + 1, False)]  # the robot has nothing to do: it passes
        if end is not None:
            pending.insert(0, (end, depth, False))
        stack.extend(reversed(pending))
    if best is None:
        return Plan(None, 0.0, {}, (), 0)
    j, _, node, terms = best
    first = _root_move(node, expander.robot)
    tied = sorted(s for s, v in by_first.items() if v - j <= 1e-12 * max(1.0, abs(j)))
    if (
        first is not None
        and len(tied) > 1
        and expander.config.ties is Ties.RANDOM
        and tie_rng is not None
    ):
        pick = tied[int(tie_rng.integers(len(tied)))]
        j, node, terms = best_of[pick]
        first = _root_move(node, expander.robot)
    ranked = tuple(sorted(by_first.items(), key=lambda t: (t[1], t[0])))
    alternatives = {s: t for s, (_, _, t) in best_of.items()}
    return Plan(first, j, terms, ranked, leaves, max(1, len(tied)) if first else 1, alternatives)


def _root_move(node: Node, robot: str) -> Move | None:
    """The robot's move at the root on this path (None: it passed)."""
    return node.path[0] if node.path and node.path[0].agent == robot else None
