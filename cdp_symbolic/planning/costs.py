"""Leaf cost terms for the receding-horizon planner (Eq. 10-11, Alg. 1, SPEC §5-6).

Each cost is a small frozen dataclass with ``__call__(root, leaf) -> (J, terms)``;
lower is better. State-only terms are memoised per (done-set, belief) in a
transposition table, so a state reached by different orders is scored once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from functools import lru_cache
from typing import ClassVar

import numpy as np

from cdp_symbolic.htn.model import NodeKind
from cdp_symbolic.inference.cdp import History, score
from cdp_symbolic.planning.rhp import Root
from cdp_symbolic.planning.tree import Node
from cdp_symbolic.policies.bank import GoalBank, PolicyBank
from cdp_symbolic.policies.compiled import CNode
from cdp_symbolic.reductions import dot


class Informativeness(Enum):
    """Sign of Eq. 11's second term (SPEC §10)."""

    SIMILARITY = "similarity"  # minimise l2 (1 - cos(bel(H), bel(F))) (default)
    CHANGE = "change"  # minimise l2 cos(bel(H), bel(F)): reward a changed belief


class GScale(Enum):
    """Scale of G(F) in Eq. 11 (SPEC §10)."""

    PROBABILITY = "probability"  # sum_g b(g|H) P_g(F) (default)
    PER_STEP = "per-step"  # its geometric mean over the |F| steps of F
    GOALS = "goals"  # sum_g b(g|H) [P_g(F) > 0]: belief mass compatible with F


@dataclass(frozen=True, slots=True)
class CostOptions:
    """The study's choices for Eq. 11 (SPEC §10); None keeps a method's own weight."""

    informativeness: Informativeness = Informativeness.SIMILARITY
    g_scale: GScale = GScale.PROBABILITY
    lambda1: float | None = None
    lambda2: float | None = None

    def weights(self, lambda1: float, lambda2: float) -> tuple[float, float]:
        """A method's (l1, l2) after the overrides; a weight an ablation sets to 0 stays 0."""
        l1 = lambda1 if self.lambda1 is None or lambda1 == 0 else self.lambda1
        l2 = lambda2 if self.lambda2 is None or lambda2 == 0 else self.lambda2
        return l1, l2

    def cdp(self, lambda1: float = 1.0, lambda2: float = 10.0) -> CdpCost:
        return CdpCost(*self.weights(lambda1, lambda2), self.informativeness, self.g_scale)


def generality(root: Root, leaf: Node) -> float:
    """G(F): P(the joint sequence continues with F | it reached H) under the bank with
    equal weights = sum_g b(g|H) prod_{s in F} pi_g(s | D)."""
    return min(1.0, max(0.0, dot(root.belief, leaf.lik)))


def scaled_generality(root: Root, leaf: Node, scale: GScale) -> float:
    """G(F) on the chosen scale; F's length counts the virtual done moves of a done-leaf."""
    if scale is GScale.GOALS:
        return min(1.0, max(0.0, dot(root.belief, (leaf.lik > 0).astype(float))))
    g = generality(root, leaf)
    if scale is GScale.PER_STEP:
        n = len(leaf.path) + len(leaf.tail)
        return g ** (1.0 / n) if n > 0 and g > 0 else g
    return g


def future_belief(leaf: Node) -> np.ndarray:
    """bel(F): goals in proportion to the likelihood of F from the current done-set."""
    z = leaf.lik.sum()
    return leaf.lik / z if z > 0 else np.zeros_like(leaf.lik)


def cosine(a: np.ndarray, b: np.ndarray) -> float:
    # the dot products in a fixed order (no BLAS, no np.linalg.norm): the same bits on
    # every CPU, so ties between leaves break the same way everywhere
    na, nb = math.sqrt(dot(a, a)), math.sqrt(dot(b, b))
    return dot(a, b) / (na * nb) if na > 0 and nb > 0 else 0.0


def entropy(p: np.ndarray) -> float:
    q = p[p > 0]
    return float(-(q * np.log2(q)).sum())


@dataclass(frozen=True, slots=True)
class CdpCost:
    """Ours (Eq. 11): J = l1 (1 - G(F)) + l2 (1 - cos(bel(H), bel(F))).

    ``l2 = 0`` is the generality-only ablation, ``l1 = 0`` the similarity-only one.
    ``informativeness = CHANGE`` uses l2 cos(...) instead; ``g_scale`` picks G's scale.
    """

    lambda1: float = 1.0
    lambda2: float = 10.0
    informativeness: Informativeness = Informativeness.SIMILARITY
    g_scale: GScale = GScale.PROBABILITY
    uses_leaf_belief: ClassVar[bool] = False
    constant_when_impossible: ClassVar[bool] = True  # J depends on F only via P_g(F)
    # (root, |b(.|H)|) of the last root scored: one norm per search, not per leaf
    _norm: list = field(default_factory=list, compare=False, repr=False)

    def __call__(self, root: Root, leaf: Node) -> tuple[float, dict[str, float]]:
        g = scaled_generality(root, leaf, self.g_scale)
        b = root.belief
        memo = self._norm
        if not memo or memo[0] is not root:
            memo[:] = [root, math.sqrt(dot(b, b))]
        # cosine(b, bel(F)), computed with exactly its operations
        lik = leaf.lik
        z = lik.sum()
        fb = lik / z if z > 0 else np.zeros_like(lik)
        na, nb = memo[1], math.sqrt(dot(fb, fb))
        sim = dot(b, fb) / (na * nb) if na > 0 and nb > 0 else 0.0
        info = 1.0 - sim if self.informativeness is Informativeness.SIMILARITY else sim
        j = self.lambda1 * (1.0 - g) + self.lambda2 * info
        return j, {"G": g, "cos": sim, "J": j}


def _key(leaf: Node) -> tuple[int, int, bytes, int | None]:
    return leaf.done, leaf.state, np.round(leaf.belief, 12).tobytes(), leaf.human


@dataclass(frozen=True, slots=True)
class GeneralCost:
    """Alg. 1's general form: J = l1 C_task - l2 M(s_leaf, H_leaf).

    C_task = the expected number of steps still to do under the leaf belief;
    M = the history-conditioned informativeness at the leaf (live goals, ``divergence``).
    """

    bank: PolicyBank
    lambda1: float = 1.0
    lambda2: float = 10.0
    divergence: str = "tv"
    table: dict = field(default_factory=dict, compare=False, repr=False)
    # (goal, its done steps) -> remaining steps: robot steps outside a goal leave it alone
    remaining: dict = field(default_factory=dict, compare=False, repr=False)

    def _remaining(self, done: int, human: int | None = None) -> np.ndarray:
        out = []
        for i, g in enumerate(self.bank.goals):
            # who did what matters only inside a non-interleaving clique's blocks
            h = human if g.root.has_block else 0
            k = (i, done & g.mask, h if h is None else h & g.mask)
            r = self.remaining.get(k)
            if r is None:
                r = g.remaining(done, h)
                self.remaining[k] = r
            out.append(r)
        return np.array(out, float)

    def __call__(self, root: Root, leaf: Node) -> tuple[float, dict[str, float]]:
        key = _key(leaf)
        got = self.table.get(key)
        if got is None:
            rem = self._remaining(leaf.done, leaf.human)
            c_task = dot(leaf.belief, rem)
            m = score(
                self.bank,
                leaf.done,
                leaf.belief,
                self.divergence,
                History.CONDITIONED,
                human=leaf.human,
            )
            got = (c_task, m)
            self.table[key] = got
        c_task, m = got
        j = self.lambda1 * c_task - self.lambda2 * m
        return j, {"C_task": c_task, "M": m, "J": j}


def map_goal(belief: np.ndarray) -> int:
    return int(np.argmax(belief))


def _branch_consistent(n: CNode, steps: int) -> bool:
    """Whether the steps ``steps`` lie in one policy of ``n``: at every choice, all of
    them inside one alternative."""
    steps &= n.mask
    if not steps or not n.has_choice:
        return True
    if n.kind is NodeKind.CHOICE:
        return any(not steps & ~c.mask and _branch_consistent(c, steps) for c in n.children)
    return all(_branch_consistent(c, steps) for c in n.children)


@lru_cache(maxsize=1 << 16)
def _can_progress(goal: GoalBank, done: int, bit: int) -> bool:
    return _branch_consistent(goal.root, (done | (1 << bit)) & goal.mask)


def progresses(goal: GoalBank, done: int, bit: int) -> bool:
    """Step ``bit`` at done-set ``done`` is progress on ``goal``: a step of the goal, not
    done, that can still be part of a completion of the goal from ``done`` (a step of a
    ``choice`` alternative the done steps have ruled out never is)."""
    if not (goal.mask >> bit) & 1 or (done >> bit) & 1:
        return False
    if not goal.root.has_choice:
        return True
    return _can_progress(goal, done & goal.mask, bit)


def path_progress(goal: GoalBank, leaf: Node, agent: str | None = None) -> tuple[int, int]:
    """(fit, off): the moves of ``leaf.path`` (of ``agent``, or of both) that are / are
    not progress on ``goal`` at the done-set before each of them."""
    done = leaf.done
    for m in leaf.path:
        done &= ~(1 << m.bit)
    fit = off = 0
    for m in leaf.path:
        if agent is None or m.agent == agent:
            if progresses(goal, done, m.bit):
                fit += 1
            else:
                off += 1
        done |= 1 << m.bit
    return fit, off


def _done_fits(goal: GoalBank, leaf: Node, agent: str | None = None) -> int:
    """A done-leaf's virtual done moves (of ``agent``, or of both) fit ``goal`` when the
    leaf completes it: finishing is the goal's own last action, never a deviation."""
    if not leaf.tail or not goal.is_complete(leaf.done):
        return 0
    return sum(1 for a in leaf.tail if agent is None or a == agent)


@dataclass(frozen=True, slots=True)
class IgmCost:
    """Information Gain Maximization (Sadigh et al. 2016), adapted as in Sec. 4.4:
    J = -(H(b_root) - H(b_leaf)) - reward * (robot steps that are progress on the MAP
        goal) + penalty * (the robot's other steps); progress: ``progresses``."""

    bank: PolicyBank
    robot: str = "robot"
    reward: float = 1.0
    penalty: float = 1.0

    def __call__(self, root: Root, leaf: Node) -> tuple[float, dict[str, float]]:
        gain = entropy(root.belief) - entropy(leaf.belief)
        goal = self.bank.goals[map_goal(root.belief)]
        fit, off = path_progress(goal, leaf, self.robot)
        fit += _done_fits(goal, leaf, self.robot)
        j = -gain - self.reward * fit + self.penalty * off
        return j, {"info_gain": gain, "fit": fit, "off": off, "J": j}


@dataclass(frozen=True, slots=True)
class DelegationCost:
    """Bayesian Delegation (Wu et al. 2021) in turns: +1 for each proposed action
    (robot's or the expected human reply) that is progress on the most likely goal
    (``progresses``: not a step of a choice alternative already ruled out)."""

    bank: PolicyBank
    uses_leaf_belief: ClassVar[bool] = False

    def __call__(self, root: Root, leaf: Node) -> tuple[float, dict[str, float]]:
        goal = self.bank.goals[map_goal(root.belief)]
        q = path_progress(goal, leaf)[0] + _done_fits(goal, leaf)
        return -float(q), {"Q": float(q), "J": -float(q)}
