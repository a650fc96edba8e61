"""Expectimax over the human's exact replies (issue 16, docs/expectimax.md).

Robot plies take the min; human plies are chance nodes with the exact predictive
probability ``P(s | H, D) = sum_g b(g | H) pi_g(s | D)`` (optionally epsilon-mixed as
the tracker's filter is), and the belief is carried down the tree by the filter's own
:func:`~cdp_symbolic.inference.belief.update`. The objective is

    E[wasted robot steps over the horizon] + lam * E[informativeness term at the leaf]

where a robot step s wastes ``1 - sum_g b(g) [s in steps(g)]`` under the belief at its
node, and the leaf term is the posterior entropy (bits) or ``-M(s_leaf, H_leaf)``. A
goal finished at a node ends the episode with its belief mass (its "done" move): that
branch wastes nothing more. Human replies are expanded in decreasing probability until
``coverage`` of the mass is reached; the mass left out is reported.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from cdp_symbolic.inference.belief import update
from cdp_symbolic.inference.cdp import History, score
from cdp_symbolic.planning.costs import entropy, progresses
from cdp_symbolic.planning.tree import Expander, Move, Node, Width
from cdp_symbolic.reductions import dot

TIE = 1e-12  # relative: first-move values this close tie


class LeafTerm(Enum):
    """The informativeness term scored at a leaf."""

    ENTROPY = "entropy"  # H(b_leaf) in bits: expected posterior entropy
    CDP = "cdp"  # -M(s_leaf, H_leaf), history-conditioned, total variation


@dataclass(frozen=True, slots=True)
class ExpectConfig:
    """The planner's settings; depth and robot width come from the TreeConfig."""

    lam: float = 1.0
    term: LeafTerm = LeafTerm.ENTROPY
    coverage: float = 0.99  # expand human replies until this much mass is covered
    divergence: str = "tv"

    def __post_init__(self) -> None:
        if not 0.0 < self.coverage <= 1.0:
            raise ValueError(f"coverage must lie in (0, 1], got {self.coverage}")
        if self.lam < 0:
            raise ValueError(f"lam must be >= 0, got {self.lam}")


@dataclass(frozen=True, slots=True)
class Value:
    """A subtree's expectation: wasted steps, the leaf term, and the mass left out."""

    waste: float
    info: float
    pruned: float = 0.0

    def total(self, lam: float) -> float:
        return self.waste + lam * self.info


@dataclass(frozen=True, slots=True)
class _Models:
    """The bank seen through the expander's likelihood cache (belief.GoalModels)."""

    ex: Expander

    def __len__(self) -> int:
        return len(self.ex.bank)

    def likelihood(self, bit: int, done: int, human: int | None = None) -> np.ndarray:
        return self.ex.likelihood(bit, done, human)


@dataclass
class Expectimax:
    """One search's state: the transposition table and the caches it shares.

    The table is keyed on (PDDL state, done-set, the belief's exact bytes, ply). The
    belief must be in the key: it depends on the order in which the human's steps were
    interleaved with the robot's, not only on the done-set (docs/expectimax.md).
    """

    ex: Expander
    config: ExpectConfig
    epsilon: float = 0.0
    history: tuple[str, ...] = ()  # the real joint history's steps (the n-gram context)
    table: dict[tuple, Value] = field(default_factory=dict)
    _member: dict[tuple[int, int], np.ndarray] = field(default_factory=dict)
    _relevant: dict[int, int] = field(default_factory=dict)
    _info: dict[tuple[int, bytes], float] = field(default_factory=dict)
    nodes: int = 0

    # -- terms ------------------------------------------------------------------
    def waste(self, bit: int, done: int, belief: np.ndarray) -> float:
        """1 - sum_g b(g) [the step is progress on g at ``done``]: the chance that the
        robot's step is extra. Progress is :func:`~cdp_symbolic.planning.costs.progresses`:
        a step of a ``choice`` alternative the done steps have ruled out is extra too."""
        key = (bit, done & self._choice_mask(bit))
        v = self._member.get(key)
        if v is None:
            v = np.array([float(progresses(g, done, bit)) for g in self.ex.bank.goals])
            self._member[key] = v
        return max(0.0, 1.0 - dot(belief, v))

    def _choice_mask(self, bit: int) -> int:
        """The done steps that can change whether ``bit`` is progress: those of the
        goals holding ``bit`` that have a choice (0 when none has): the cache key."""
        got = self._relevant.get(bit)
        if got is None:
            got = 0
            for g in self.ex.bank.goals:
                if (g.mask >> bit) & 1:
                    got |= g.mask if g.root.has_choice else 1 << bit
            self._relevant[bit] = got
        return got

    def info(self, done: int, belief: np.ndarray, human: int | None = None) -> float:
        """The leaf term at (done, belief); 0 when lam = 0 (never read). ``human``: the
        steps of ``done`` that the human did (every method here takes it: SPEC §2)."""
        if self.config.lam == 0:
            return 0.0
        if self.config.term is LeafTerm.ENTROPY:
            return entropy(belief)
        # unweighted history-conditioned M reads the belief only through its support
        h = self.ex.who(human)
        key = (done, (belief > 0).tobytes(), h)
        got = self._info.get(key)
        if got is None:
            got = -score(
                self.ex.bank, done, belief, self.config.divergence, History.CONDITIONED, human=h
            )
            self._info[key] = got
        return got

    def ended_info(
        self, done: int, belief: np.ndarray, fin: np.ndarray, human: int | None = None
    ) -> float:
        """The leaf term of a branch that the true goal's "done" move ends.

        Entropy: of the belief over the goals just finished (0 when one finished).
        CDP: M at this done-set under the node's belief before the split, where each
        finished goal's only move is "done" (as in M(s, H)): the revealing move.
        """
        if self.config.term is LeafTerm.ENTROPY:
            post = belief * fin
            return self.info(done, post / post.sum(), human)
        return self.info(done, belief, human)

    # -- the recursion ----------------------------------------------------------
    def value(
        self,
        state: int,
        done: int,
        belief: np.ndarray,
        ply: int,
        path: tuple[Move, ...] = (),
        human: int | None = None,
    ) -> Value:
        """The expectimax value of a node: split off the ended mass, then recurse."""
        key = (state, done, belief.tobytes(), ply, self.ex.who(human))
        if self.ex.config.width is Width.NGRAM:  # the n-gram width reads the path
            key += (tuple(m.step for m in path),)
        got = self.table.get(key)
        if got is not None:
            return got
        self.nodes += 1
        fin = 1.0 - self.ex.unfinished(done)
        p_end = dot(belief, fin)
        keep = belief * (1.0 - fin)
        z = keep.sum()
        if p_end > 0 and z > 0:
            end = self.ended_info(done, belief, fin, human)
            run = self._running(state, done, keep / z, ply, path, human)
            q = z / (z + p_end)  # the belief's share of unfinished goals
            got = Value(q * run.waste, (1 - q) * end + q * run.info, q * run.pruned)
        elif p_end > 0:  # every goal with belief is finished: the episode is over
            got = Value(0.0, self.ended_info(done, belief, fin, human))
        else:
            got = self._running(state, done, belief, ply, path, human)
        self.table[key] = got
        return got

    def _running(
        self,
        state: int,
        done: int,
        belief: np.ndarray,
        ply: int,
        path: tuple[Move, ...],
        human: int | None = None,
    ) -> Value:
        """The value while the episode runs: a leaf, a robot min or a chance node."""
        if ply >= self.ex.config.depth:
            return Value(0.0, self.info(done, belief, human))
        if ply % 2 == 0:
            moves = self.robot_moves(state, done, belief, path, human)
            if not moves:  # the robot passes
                return self.value(state, done, belief, ply + 1, path, human)
            return min(
                (self.robot_child(state, done, belief, ply, path, m, human) for m in moves),
                key=lambda v: v.total(self.config.lam),
            )
        replies, probs, left = self.replies(state, done, belief, human)
        if not replies:  # no human reply is possible: a leaf, as in the paper's tree
            return Value(0.0, self.info(done, belief, human))
        last = ply + 1 >= self.ex.config.depth and self.config.lam == 0
        waste = info = pruned = 0.0
        covered = float(probs.sum())
        for m, p in zip(replies, probs, strict=True):
            post = belief if last else self.posterior(state, done, belief, m.bit, human)
            v = self.value(
                self.ex.task.successor(state, m.action),
                done | (1 << m.bit),
                post,
                ply + 1,
                path + (m,),
                None if human is None else human | (1 << m.bit),
            )
            waste += p * v.waste
            info += p * v.info
            pruned += p * v.pruned
        # the expanded replies' conditional expectation; the left-out mass is reported
        return Value(waste / covered, info / covered, left + pruned)

    def robot_child(
        self,
        state: int,
        done: int,
        belief: np.ndarray,
        ply: int,
        path: tuple[Move, ...],
        m: Move,
        human: int | None = None,
    ) -> Value:
        """A robot move's value: its expected waste plus the value after it (robot steps
        change D but are no evidence: the belief is unchanged)."""
        v = self.value(
            self.ex.task.successor(state, m.action),
            done | (1 << m.bit),
            belief,
            ply + 1,
            path + (m,),
            human,
        )
        return Value(self.waste(m.bit, done, belief) + v.waste, v.info, v.pruned)

    def robot_moves(
        self,
        state: int,
        done: int,
        belief: np.ndarray,
        path: tuple[Move, ...],
        human: int | None = None,
    ) -> list[Move]:
        """The tree's robot width rule (top-B by the belief mixture, n-gram, or full)."""
        # lik unread
        node = Node(state, done, belief, belief, path, human=human)
        return self.ex.robot_moves(node, self.history)

    def posterior(
        self, state: int, done: int, belief: np.ndarray, bit: int, human: int | None = None
    ) -> np.ndarray:
        """The filter's update after the human does ``bit`` (with its epsilon and the
        expander's switching hazard)."""
        n_app = len(self.ex.moves(state, done, self.ex.human)) if self.epsilon > 0 else 0
        return update(
            _Models(self.ex),
            belief,
            bit,
            done,
            self.epsilon,
            n_app,
            hazard=self.ex.hazard,
            human=human,
        ).belief

    def replies(
        self, state: int, done: int, belief: np.ndarray, human: int | None = None
    ) -> tuple[list[Move], np.ndarray, float]:
        """The human's applicable replies with P(s | H, D), most likely first (then by
        name), cut once ``coverage`` of the mass is covered; and the mass left out."""
        moves = self.ex.moves(state, done, self.ex.human)
        if not moves:
            return [], np.zeros(0), 0.0
        dense = self.ex.bank.mixture(done, belief, self.ex.who(human))
        p = dense[[m.bit for m in moves]]
        z = p.sum()
        # normalised over the applicable steps, as the simulated human draws them
        p = p / z if z > 0 else np.full(len(moves), 1.0 / len(moves))
        if self.epsilon > 0:
            p = (1.0 - self.epsilon) * p + self.epsilon / len(moves)
        order = sorted(
            (i for i in range(len(moves)) if p[i] > 0), key=lambda i: (-p[i], moves[i].step)
        )
        keep, cum, budget = [], 0.0, 1.0 - self.config.coverage
        for i in order:
            if keep and 1.0 - cum <= budget:
                break
            keep.append(i)
            cum += float(p[i])
        return [moves[i] for i in keep], p[keep], max(0.0, 1.0 - cum)

    # -- the root ---------------------------------------------------------------
    def first_moves(
        self, state: int, done: int, belief: np.ndarray, human: int | None = None
    ) -> list[tuple[Move, Value]]:
        """Each robot first move with its value. The robot acts only while the true goal
        is unfinished, so the root's belief is conditioned on that when it can be.
        ``human``: the steps of ``done`` that the human did (``Tracker.human_done``)."""
        keep = belief * self.ex.unfinished(done)
        if keep.sum() > 0:
            belief = keep / keep.sum()
        return [
            (m, self.robot_child(state, done, belief, 0, (), m, human))
            for m in self.robot_moves(state, done, belief, (), human)
        ]
