"""Receding-horizon search tree over the grounded PDDL task (Alg. 1-2, SPEC §5).

Levels alternate: the robot branches over its applicable actions (every one, or the
top-B by the belief mixture), the human over its likely responses (top-B of the
belief-weighted mixture or of the most likely goal, sampled, or an n-gram model).
Successor states come from the grounded task, so any domain works unchanged.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from cdp_symbolic.grounding.task import GroundTask
from cdp_symbolic.inference.belief import bayes, switch_prior
from cdp_symbolic.policies.bank import PolicyBank
from cdp_symbolic.policies.moves import Move, open_moves

__all__ = ["Expander", "HumanModel", "Move", "Node", "Ties", "TreeConfig", "Width"]


class Width(Enum):
    """Which robot actions a robot ply branches over (SPEC §10)."""

    BELIEF = "belief"  # top-B by the belief mixture, then goal share, then name (default)
    NGRAM = "ngram"  # top-B by the n-gram model (the paper's get_actions)
    FULL = "full"  # every applicable robot action (in the same order as BELIEF)


class Ties(Enum):
    """How the planner picks among first moves whose best leaves cost the same."""

    ORDER = "order"  # the earliest leaf in the expansion order (default; robot_moves)
    RANDOM = "random"  # uniformly, from the episode's tie generator


class HumanModel(Enum):
    """How the tree expands the human's replies."""

    MIXTURE = "mixture"  # top-B of sum_g b(g) pi_g(. | D)  (exact; default)
    MAP = "map"  # top-B of the most likely goal's pi
    SAMPLED = "sampled"  # B distinct draws from the mixture
    NGRAM = "ngram"  # top-B of the n-gram model (the paper's option)


@dataclass(frozen=True, slots=True)
class TreeConfig:
    """Search settings; the paper's defaults are depth 4 and B = 5."""

    depth: int = 4
    robot_top: int | None = 5
    human_top: int = 5
    human_model: HumanModel = HumanModel.MIXTURE
    width: Width = Width.BELIEF
    ties: Ties = Ties.ORDER


@dataclass(frozen=True, slots=True)
class Node:
    """A tree node: PDDL state, done-set, belief, and the likelihood of the future F.

    ``lik[g]`` = P_g(F | D_root): the product of pi_g over every step of F (both
    agents), the quantity behind G(F) and bel(F). A goal that F completes continues
    with a virtual "done" move of probability 1 (as in M(s, H)) and gives any real
    step after that probability 0. ``tail`` lists the agents of those virtual moves
    on a *done-leaf*: the path ended there, padded to the horizon. ``human``: the
    steps of ``done`` that the human did (the root's ``Tracker.human_done`` plus the
    path's human moves; SPEC §2: pi reads who did what); None: not known, read as
    ``GoalBank._key`` says.
    """

    state: int
    done: int
    belief: np.ndarray
    lik: np.ndarray
    path: tuple[Move, ...] = ()
    tail: tuple[str, ...] = ()
    human: int | None = None

    @property
    def future(self) -> tuple[Move, ...]:
        return self.path


def _by_step(m: Move) -> str:
    return m.step


@dataclass
class Expander:
    """Candidate generation with caches shared across one search (the transposition
    table for per-step likelihood vectors and node candidates)."""

    task: GroundTask
    bank: PolicyBank
    config: TreeConfig
    robot: str = "robot"
    human: str = "human"
    ngram: Callable[[list[str], set[str]], dict[str, float]] | None = None
    # the filter's goal-switching hazard (SPEC §11): the switch prior is applied before
    # each simulated human step's Bayes update; 0 skips it (today's tree, bit for bit)
    hazard: float = 0.0
    _lik: dict[tuple[int, int, int | None], np.ndarray] = field(default_factory=dict)
    _cands: dict[tuple[int, int, str], list[Move]] = field(default_factory=dict)
    _open: dict[int, np.ndarray] = field(default_factory=dict)
    _step_lik: dict[tuple[int, int, int | None], np.ndarray] = field(default_factory=dict)
    _share: dict[int, int] = field(default_factory=dict)
    _replies: dict[tuple[int, int, bytes, int | None], list[Move]] = field(default_factory=dict)
    # the human's Move for each step bit (None: the human has no action for it)
    _human_acts: dict[int, Move | None] = field(default_factory=dict)
    # whether some goal has a non-interleaving clique (only then does pi read ``human``)
    _blocks: bool | None = None

    def who(self, human: int | None) -> int | None:
        """``human`` as the caches' key: who did what matters only for the blocks of
        non-interleaving cliques, so without any it is dropped (one cache entry per D)."""
        if self._blocks is None:
            self._blocks = any(g.root.has_block for g in self.bank.goals)
        return human if self._blocks else 0

    def unfinished(self, done: int) -> np.ndarray:
        """1.0 for every goal not complete at ``done``, 0.0 for the finished ones."""
        v = self._open.get(done)
        if v is None:
            v = np.array([0.0 if g.is_complete(done) else 1.0 for g in self.bank.goals])
            self._open[done] = v
        return v

    def likelihood(self, bit: int, done: int, human: int | None = None) -> np.ndarray:
        """pi_g(s | D) for every goal, cached by (s, D, who did D's steps)."""
        h = self.who(human)
        key = (bit, done, h)
        v = self._lik.get(key)
        if v is None:
            v = self.bank.likelihood(bit, done, h)
            self._lik[key] = v
        return v

    def moves(self, state: int, done: int, agent: str) -> list[Move]:
        """Applicable actions of ``agent`` whose step is not done yet, by name."""
        key = (state, done, agent)
        got = self._cands.get(key)
        if got is None:
            got = open_moves(self.task, self.bank.vocab, state, done, agent)
            for mv in got:
                if mv.bit is None:  # the planner scores steps by bit: it needs one
                    raise KeyError(mv.step)
            got.sort(key=_by_step)
            self._cands[key] = got
        return got

    def share(self, bit: int) -> int:
        """How many goals contain the step (the robot width's second key)."""
        n = self._share.get(bit)
        if n is None:
            n = sum(1 for g in self.bank.goals if (g.mask >> bit) & 1)
            self._share[bit] = n
        return n

    def mixture(
        self,
        moves: list[Move],
        done: int,
        belief: np.ndarray,
        use_map: bool = False,
        human: int | None = None,
    ) -> np.ndarray:
        """Next-step probability of each move under the belief (or the MAP goal);
        ``human``: the steps of ``done`` that the human did."""
        if not moves:
            return np.zeros(0)
        w = belief
        if use_map:
            w = np.zeros_like(belief)
            w[int(np.argmax(belief))] = 1.0
        return self.bank.mixture(done, w, self.who(human))[[m.bit for m in moves]]

    def robot_moves(self, node: Node, history: tuple[str, ...] = ()) -> list[Move]:
        """The robot's width rule at ``node``, best first (probability, then goals sharing
        the step, then name, for any number of candidates); ``history``: the real joint
        history's steps before the root (the n-gram width's context)."""
        moves = self.moves(node.state, node.done, self.robot)
        top = self.config.robot_top
        if len(moves) <= 1:
            return moves
        # one order whatever the number of candidates (issue 22): probability, then the
        # number of goals sharing the step, then name; the width only cuts the list
        score = None
        if self.config.width is Width.NGRAM and top is not None:  # the n-gram cuts the list
            score = self._ngram_scores(moves, node, history)
        if score is None or not score.any():
            score = self.mixture(moves, node.done, node.belief, human=node.human)
        share = [self.share(m.bit) for m in moves]
        order = sorted(range(len(moves)), key=lambda i: (-score[i], -share[i], moves[i].step))
        if top is not None and self.config.width is not Width.FULL:
            order = order[:top]
        return [moves[i] for i in order]

    def _ngram_scores(self, moves: list[Move], node: Node, history: tuple[str, ...]) -> np.ndarray:
        """The n-gram model's next-step probability of each move after H + path."""
        if self.ngram is None:
            raise ValueError("the n-gram width or human model needs Expander.ngram")
        hist = [*history, *(m.step for m in node.path)]
        dist = self.ngram(hist, set(self.bank.vocab.names(node.done)))
        return np.array([dist.get(m.step, 0.0) for m in moves])

    def human_moves(
        self, node: Node, rng: np.random.Generator | None, history: tuple[str, ...] = ()
    ) -> list[Move]:
        """The human's expanded replies at ``node``; ``history`` as in :meth:`robot_moves`."""
        cfg = self.config
        if cfg.human_model in (HumanModel.MIXTURE, HumanModel.MAP):
            # a transposition table: the replies depend on (state, done, belief) only
            key = (node.state, node.done, node.belief.tobytes(), self.who(node.human))
            got = self._replies.get(key)
            if got is None:
                got = self._human_moves(node, rng, history)
                self._replies[key] = got
            return got
        return self._human_moves(node, rng, history)

    def _human_action(self, bit: int) -> Move | None:
        """The human's Move for a step bit (None: the human cannot do that step)."""
        if bit in self._human_acts:
            return self._human_acts[bit]
        a = self.task.step_action(self.human, self.bank.vocab.steps[bit])
        mv = None if a is None else Move(self.human, self.bank.vocab.steps[bit], a, bit)
        self._human_acts[bit] = mv
        return mv

    def _live_replies(self, node: Node) -> list[Move]:
        """Mixture/MAP replies without listing every applicable action: the steps with
        positive mixture mass whose human action is applicable, ranked as
        ``_human_moves`` ranks them (the same set, the same order)."""
        cfg = self.config
        w = node.belief
        if cfg.human_model is HumanModel.MAP:
            w = np.zeros_like(node.belief)
            w[int(np.argmax(node.belief))] = 1.0
        dense = self.bank.mixture(node.done, w, self.who(node.human))
        acts = self.task.actions
        live = []
        for bit in np.flatnonzero(dense > 0).tolist():
            if (node.done >> bit) & 1:
                continue
            mv = self._human_action(bit)
            if mv is not None and acts[mv.action].applicable(node.state):
                live.append((-dense[bit], mv.step, mv))
        live.sort(key=lambda t: (t[0], t[1]))
        return [mv for _, _, mv in live[: cfg.human_top]]

    def _human_moves(
        self, node: Node, rng: np.random.Generator | None, history: tuple[str, ...]
    ) -> list[Move]:
        cfg = self.config
        if cfg.human_model in (HumanModel.MIXTURE, HumanModel.MAP):
            return self._live_replies(node)
        moves = self.moves(node.state, node.done, self.human)
        if cfg.human_model is HumanModel.NGRAM:
            score = self._ngram_scores(moves, node, history)
            if not score.any():  # the paper's fallback: the belief's likely goals
                score = self.mixture(moves, node.done, node.belief, human=node.human)
        else:
            score = self.mixture(
                moves,
                node.done,
                node.belief,
                use_map=cfg.human_model is HumanModel.MAP,
                human=node.human,
            )
        live = [i for i in range(len(moves)) if score[i] > 0]
        if cfg.human_model is HumanModel.SAMPLED and rng is not None and live:
            p = score[live] / score[live].sum()
            k = min(cfg.human_top, len(live))
            pick = rng.choice(len(live), size=k, replace=False, p=p)
            return [moves[live[i]] for i in sorted(pick)]
        live.sort(key=lambda i: (-score[i], moves[i].step))
        return [moves[i] for i in live[: cfg.human_top]]

    def child(self, node: Node, move: Move, update_belief: bool = True) -> Node:
        """The node after ``move``; ``update_belief=False`` keeps the parent's belief (a
        leaf whose cost never reads it)."""
        # a goal finished at node.done has only its virtual "done" move left
        key = (move.bit, node.done, self.who(node.human))
        lik_step = self._step_lik.get(key)
        if lik_step is None:
            lik_step = self.likelihood(move.bit, node.done, node.human) * self.unfinished(node.done)
            self._step_lik[key] = lik_step
        human = node.human
        if human is not None and move.agent == self.human:
            human |= 1 << move.bit
        belief = node.belief
        if update_belief and move.agent == self.human:
            prior = switch_prior(belief, self.hazard) if self.hazard > 0 else belief
            post = bayes(prior, lik_step)
            belief = prior if post is None else post
        return Node(
            self.task.successor(node.state, move.action),
            node.done | (1 << move.bit),
            belief,
            node.lik * lik_step,
            node.path + (move,),
            human=human,
        )

    def done_leaf(self, node: Node, ply: int) -> Node | None:
        """The leaf "F ends here": the goals that F has just finished take their virtual
        done move (probability 1) for the plies ``ply .. depth - 1``; every other goal
        gets probability 0. None when F finishes no goal it is compatible with."""
        fin = (1.0 - self.unfinished(node.done)) * (node.lik > 0)
        if not node.path or not fin.any():
            return None
        post = node.belief * fin
        z = post.sum()
        tail = tuple(
            self.robot if p % 2 == 0 else self.human for p in range(ply, self.config.depth)
        )
        return Node(
            node.state,
            node.done,
            post / z if z > 0 else fin / fin.sum(),
            node.lik * fin,
            node.path,
            tail,
            node.human,
        )
