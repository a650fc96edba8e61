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
from cdp_symbolic.policies.bank import PolicyBank


class HumanModel(Enum):
    """How the tree expands the human's replies."""

    MIXTURE = "mixture"  # top-B of sum_g b(g) pi_g(. | D)  (exact; default)
    MAP = "map"          # top-B of the most likely goal's pi
    SAMPLED = "sampled"  # B distinct draws from the mixture
    NGRAM = "ngram"      # top-B of the n-gram model (the paper's option)


@dataclass(frozen=True, slots=True)
class TreeConfig:
    """Search settings; the paper's defaults are depth 4 and B = 5."""

    depth: int = 4
    robot_top: int | None = 5
    human_top: int = 5
    human_model: HumanModel = HumanModel.MIXTURE


@dataclass(frozen=True, slots=True)
class Move:
    agent: str
    step: str
    action: int
    bit: int


@dataclass(frozen=True, slots=True)
class Node:
    """A tree node: PDDL state, done-set, belief, and the likelihood of the future F.

    ``lik[g]`` = P_g(F | D_root): the product of pi_g over every step of F (both
    agents), the quantity behind G(F) and bel(F).
    """

    state: int
    done: int
    belief: np.ndarray
    lik: np.ndarray
    path: tuple[Move, ...] = ()

    @property
    def future(self) -> tuple[Move, ...]:
        return self.path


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
    history: list[str] = field(default_factory=list)  # the real joint history (n-gram context)
    _lik: dict[tuple[int, int], np.ndarray] = field(default_factory=dict)
    _cands: dict[tuple[int, int, str], list[Move]] = field(default_factory=dict)

    def likelihood(self, bit: int, done: int) -> np.ndarray:
        """pi_g(s | D) for every goal, cached by (s, D)."""
        key = (bit, done)
        v = self._lik.get(key)
        if v is None:
            v = self.bank.likelihood(bit, done)
            self._lik[key] = v
        return v

    def moves(self, state: int, done: int, agent: str) -> list[Move]:
        """Applicable actions of ``agent`` whose step is not done yet, by name."""
        key = (state, done, agent)
        got = self._cands.get(key)
        if got is None:
            idx = self.bank.vocab.index
            got = []
            for a in self.task.applicable(state):
                act = self.task.actions[a]
                if act.agent == agent:
                    bit = idx[act.step]
                    if not (done >> bit) & 1:
                        got.append(Move(agent, act.step, a, bit))
            got.sort(key=lambda m: m.step)
            self._cands[key] = got
        return got

    def mixture(self, moves: list[Move], done: int, belief: np.ndarray,
                use_map: bool = False) -> np.ndarray:
        """Next-step probability of each move under the belief (or the MAP goal)."""
        if not moves:
            return np.zeros(0)
        w = belief
        if use_map:
            w = np.zeros_like(belief)
            w[int(np.argmax(belief))] = 1.0
        return self.bank.mixture(done, w)[[m.bit for m in moves]]

    def robot_moves(self, node: Node) -> list[Move]:
        moves = self.moves(node.state, node.done, self.robot)
        top = self.config.robot_top
        if top is None or len(moves) <= top:
            return moves
        score = self.mixture(moves, node.done, node.belief)
        share = np.array([sum(1 for g in self.bank.goals if (g.mask >> m.bit) & 1)
                          for m in moves])
        order = sorted(range(len(moves)), key=lambda i: (-score[i], -share[i], moves[i].step))
        return [moves[i] for i in order[:top]]

    def human_moves(self, node: Node, rng: np.random.Generator | None) -> list[Move]:
        moves = self.moves(node.state, node.done, self.human)
        cfg = self.config
        if cfg.human_model is HumanModel.NGRAM:
            if self.ngram is None:
                raise ValueError("HumanModel.NGRAM needs an n-gram model (Expander.ngram)")
            hist = self.history + [m.step for m in node.path]
            done_steps = set(self.bank.vocab.names(node.done))
            dist = self.ngram(hist, done_steps)
            score = np.array([dist.get(m.step, 0.0) for m in moves])
            if not score.any():  # the paper's fallback: the belief's likely goals
                score = self.mixture(moves, node.done, node.belief)
        else:
            score = self.mixture(moves, node.done, node.belief,
                                 use_map=cfg.human_model is HumanModel.MAP)
        live = [i for i in range(len(moves)) if score[i] > 0]
        if cfg.human_model is HumanModel.SAMPLED and rng is not None and live:
            p = score[live] / score[live].sum()
            k = min(cfg.human_top, len(live))
            pick = rng.choice(len(live), size=k, replace=False, p=p)
            return [moves[live[i]] for i in sorted(pick)]
        live.sort(key=lambda i: (-score[i], moves[i].step))
        return [moves[i] for i in live[: cfg.human_top]]

    def child(self, node: Node, move: Move) -> Node:
        lik_step = self.likelihood(move.bit, node.done)
        belief = node.belief
        if move.agent == self.human:
            post = belief * lik_step
            z = post.sum()
            belief = post / z if z > 0 else belief
        return Node(self.task.successor(node.state, move.action), node.done | (1 << move.bit),
                    belief, node.lik * lik_step, node.path + (move,))
