"""Policy banks: per goal, exact |P_g|, C_g(D), enabled_g(D) and pi_g(s|D) (SPEC §2-3).

``pi_g(s | D)`` = (completions of D that start with s) / ``C_g(D)``, D's distinct
completions as SPEC §2 defines them (:mod:`cdp_symbolic.policies.compiled`): a human
who follows a uniformly drawn completion. At a human-only prefix set this is
``C_g(D + {s}) / C_g(D)``. Who did a step matters only for non-interleaving cliques,
so every method takes ``human``, the steps of D that the human did (None: not
known, read as a human-only history where that has a completion: ``GoalBank._key``).
For interleaving chain/clique networks ``pi`` is computed without big integers as a
product, over the clique ancestors of s, of
``(remaining steps in s's child) / (remaining steps in the clique)``.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from cdp_symbolic.grounding.task import iter_bits
from cdp_symbolic.htn.model import Goal, GoalSet, NodeKind
from cdp_symbolic.policies.compiled import (
    CNode,
    Completions,
    compile_node,
    complete,
    count_poly,
    count_simple,
    kept,
)
from cdp_symbolic.types import DoneSet

_CACHE_LIMIT = 1 << 17


class StepVocab:
    """The domain's steps as bit positions: a done-set is an ``int`` over them."""

    __slots__ = ("steps", "index")

    def __init__(self, steps: Iterable[str]) -> None:
        self.steps: tuple[str, ...] = tuple(sorted(set(steps)))
        self.index: dict[str, int] = {s: i for i, s in enumerate(self.steps)}

    def __len__(self) -> int:
        return len(self.steps)

    def mask(self, steps: Iterable[str]) -> DoneSet:
        m = 0
        for s in steps:
            m |= 1 << self.index[s]
        return DoneSet(m)

    def names(self, mask: DoneSet) -> list[str]:
        return [self.steps[b] for b in iter_bits(mask)]


FastEntry = tuple[int, tuple[tuple[int, int], ...]]


@dataclass(frozen=True, slots=True)
class FastTable(Mapping[int, FastEntry]):
    """The fast ``pi`` table of a goal without choices or ordered cliques, read-only: per
    step bit, (predecessor mask, ((child mask, clique mask), ...)), so that
    ``pi_g(s | D) = prod |child - D| / |clique - D|`` once the predecessors are done."""

    entries: dict[int, FastEntry]

    def __getitem__(self, bit: int) -> FastEntry:
        return self.entries[bit]

    def __iter__(self) -> Iterator[int]:
        return iter(self.entries)

    def __len__(self) -> int:
        return len(self.entries)


def _fast_tables(root: CNode) -> dict[int, FastEntry] | None:
    """Per step bit: (predecessor mask, ((child mask, clique mask), ...)), or None."""
    if root.has_choice or any(n.kind is NodeKind.CLIQUE and not n.interleave for n in _walk(root)):
        return None
    out: dict[int, FastEntry] = {}

    def rec(n: CNode, pred: int, ratio: tuple[tuple[int, int], ...]) -> None:
        if n.kind is NodeKind.STEP:
            out[n.bit] = (pred, ratio)
            return
        before = 0
        for c in n.children:
            if n.kind is NodeKind.CHAIN:
                rec(c, pred | before, ratio)
                before |= c.mask
            else:
                rec(c, pred, ratio + ((c.mask, n.mask),))

    rec(root, 0, ())
    return out


def _walk(n: CNode):
    yield n
    for c in n.children:
        yield from _walk(c)


class GoalBank:
    """The policy bank of one goal: every linearization of its CC-HTN."""

    def __init__(self, goal: Goal, vocab: StepVocab) -> None:
        self.goal = goal
        self.name = goal.name
        self.vocab = vocab
        self.root = compile_node(goal.htn, vocab.index)
        self.mask = self.root.mask
        self.bits: tuple[int, ...] = tuple(iter_bits(self.mask))
        table = _fast_tables(self.root)
        # read-only: PolicyBank.likelihood, the learned posterior and the vectorised
        # CDP scores read it as a value of the goal
        self.fast: FastTable | None = None if table is None else FastTable(table)
        # step bit -> (pred | step, pred, step) of each step that waits on it, its
        # predecessors and itself as masks: enabled at D iff D & (pred | step) == pred
        self._unlocks: dict[int, tuple[tuple[int, int, int], ...]] = {}
        for c, (pred, _) in (table or {}).items():
            for b in iter_bits(pred):
                entry = (pred | (1 << c), pred, 1 << c)
                self._unlocks[b] = self._unlocks.get(b, ()) + (entry,)
        self._waits: np.ndarray | None = None  # enabled_rows' predecessor matrix
        self._count: dict[int, int] = {}  # fast goals: D -> C_g(D)
        self._next: dict[tuple[int, int], tuple[int, dict[int, int]]] = {}
        self._dist: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
        self._lengths = count_poly(self.root, 0)

    # -- counts ---------------------------------------------------------------
    @property
    def num_policies(self) -> int:
        """|P_g|, exact."""
        return self.count(DoneSet(0))

    @property
    def mean_length(self) -> float:
        """Mean number of steps of a uniformly drawn policy."""
        total = sum(self._lengths.values())
        return sum(ln * c for ln, c in self._lengths.items()) / total

    @property
    def max_length(self) -> int:
        """Steps of the longest policy (choices: the longest branch)."""
        return max(self._lengths)

    def _key(self, done: int, human: int | None) -> tuple[int, int]:
        """(D, the human's steps of D) as this goal reads them; who did a step matters
        only for the blocks of non-interleaving cliques.

        ``human`` None (a caller that does not know who did what) reads D as a
        human-only history, the human did all of it, and when that reading has no
        completion (two blocks of one clique started and unfinished: a human-only
        history reaches that only through a step of pi 0), as the robot's (no block
        started), so that such a caller never finds a goal stuck. Callers that replay a
        joint history pass ``human`` (``Tracker.human_done``).
        """
        d = done & self.mask
        if not self.root.has_block:
            return d, 0
        if human is not None:
            return d, human & d
        return (d, d) if self._next_at(d, d)[0] else (d, 0)

    def _next_at(self, d: int, h: int) -> tuple[int, dict[int, int]]:
        got = self._next.get((d, h))
        if got is None:
            got = self._completions(d, h)
            if len(self._next) >= _CACHE_LIMIT:
                self._next.clear()
            self._next[d, h] = got
        return got

    def count(self, done: DoneSet, human: int | None = None) -> int:
        """C_g(D): the distinct completions of ``done`` (SPEC §2), 1 when g is complete
        (the empty one). ``human``: the steps of ``done`` that the human did (None:
        not known; read as :meth:`_key` says: a human-only history)."""
        if self.fast is not None:
            key = done & self.mask
            got = self._count.get(key)
            if got is None:
                got = count_simple(self.root, key)[1]
                if len(self._count) >= _CACHE_LIMIT:
                    self._count.clear()
                self._count[key] = got
            return got
        return self.next_counts(done, human)[0]

    def next_counts(self, done: DoneSet, human: int | None = None) -> tuple[int, dict[int, int]]:
        """(C_g(D), {step bit s: completions of D that start with s}), exact integers
        (SPEC §2); the second part sums to the first unless g is complete (C = 1, no
        step) or has no completion (C = 0). ``human`` as in :meth:`count`."""
        if self.fast is not None:
            d = done & self.mask
            if not self.mask & ~d:
                return 1, {}
            return self.count(DoneSet(d)), {
                b: self.count(DoneSet(d | (1 << b))) for b in self.enabled(DoneSet(d))
            }
        return self._next_at(*self._key(done, human))

    def _completions(self, d: int, h: int) -> tuple[int, dict[int, int]]:
        if complete(self.root, d):
            return 1, {}
        comp = Completions(d, h)
        total = sum(comp.lang(self.root)[1].values())
        firsts: dict[int, int] = {}
        if total:
            for b, words in sorted(comp.firsts(self.root).items()):
                k = sum(words.values())
                if k:
                    firsts[b] = k
        return total, firsts

    def realized_length(self, done: DoneSet) -> int:
        """Steps of the resolution that ``done`` completes (choices: of the alternatives
        R(D) keeps, the first complete one; else the first kept)."""

        def need(n: CNode) -> int:
            if n.kind is NodeKind.STEP:
                return 1
            if n.kind is NodeKind.CHOICE:
                keep = kept(n, done)
                return need(next((c for c in keep if complete(c, done)), keep[0]))
            return sum(need(c) for c in n.children)

        return need(self.root) if self.root.has_choice else len(self.bits)

    def remaining(self, done: DoneSet, human: int | None = None) -> int:
        """How many of g's steps are still to do (on the shortest completion of D)."""
        if self.is_complete(done):
            return 0
        if self.fast is not None:
            return (self.mask & ~done).bit_count()
        d, h = self._key(done, human)
        lens = Completions(d, h).lang(self.root)[1]
        return min(lens) if lens else 0

    def is_complete(self, done: DoneSet) -> bool:
        """All of g's steps (with choices: of one resolution that R(D) keeps) are done;
        who did them does not matter."""
        if not self.root.has_choice:
            return not self.mask & ~done
        return complete(self.root, done & self.mask)

    # -- next-step distribution -----------------------------------------------
    def enabled(self, done: DoneSet, human: int | None = None) -> list[int]:
        """enabled_g(D) as step bits, ascending: the steps that start a completion."""
        if self.fast is not None:
            rem = ~done
            return [b for b in self.bits if (rem >> b) & 1 and not self.fast[b][0] & rem]
        return sorted(self.next_counts(done, human)[1])

    def enabled_mask(self, done: DoneSet, human: int | None = None) -> int:
        """enabled_g(D) as one bitmask over the step bits."""
        out = 0
        for b in self.enabled(done, human):
            out |= 1 << b
        return out

    def enabled_after(self, enabled: int, done: DoneSet, bit: int) -> int:
        """``enabled_mask(done | 1 << bit)`` (a human-only history), given ``enabled ==
        enabled_mask(done)``.

        With a fast table only the steps that wait on ``bit`` can join: a step enabled
        at ``done | bit`` but not at ``done`` has ``bit`` among its predecessors.
        """
        nd = done | (1 << bit)
        if self.fast is None:
            return self.enabled_mask(DoneSet(nd))
        out = enabled & ~(1 << bit)
        for need, pred, step in self._unlocks.get(bit, ()):
            if nd & need == pred:
                out |= step
        return out

    def enabled_rows(self, done: np.ndarray) -> np.ndarray:
        """enabled_g(D) for many human-only D at once: ``done`` holds each D as a uint64
        mask over :attr:`bits` (bit j: step ``bits[j]``; at most 64 steps); the answer is
        boolean, a row per D and a column per step of :attr:`bits`."""
        bits, fast = self.bits, self.fast
        if fast is None:
            out = np.zeros((len(done), len(bits)), bool)
            for r, d in enumerate(done.tolist()):
                en = self.enabled_mask(
                    DoneSet(sum(1 << b for j, b in enumerate(bits) if d >> j & 1))
                )
                out[r] = [(en >> b) & 1 for b in bits]
            return out
        if self._waits is None:  # per step, its predecessors over bits
            waits = [sum(1 << j for j, c in enumerate(bits) if fast[b][0] >> c & 1) for b in bits]
            self._waits = np.array(waits, np.uint64)
        d = done[:, None]
        own = np.uint64(1) << np.arange(len(bits), dtype=np.uint64)
        return ((d & own) == 0) & ((d & self._waits) == self._waits)

    def pi(self, bit: int, done: DoneSet, human: int | None = None) -> float:
        """pi_g(s | D) for step bit ``s``: the share of D's completions that start with s
        (SPEC §2; 0 when none does, and for every s once g is complete). ``human``: the
        steps of ``done`` the human did (None: not known, see :meth:`_key`)."""
        fast = self.fast
        if fast is not None:
            entry = fast.get(bit)
            rem = ~done
            if entry is None or not (rem >> bit) & 1 or entry[0] & rem:
                return 0.0
            p = 1.0
            for child, clique in entry[1]:
                p *= (child & rem).bit_count() / (clique & rem).bit_count()
            return p
        total, firsts = self.next_counts(done, human)
        k = firsts.get(bit, 0)
        return k / total if k else 0.0

    def pi_exact(self, bit: int, done: DoneSet, human: int | None = None) -> Fraction:
        """pi_g(s | D) as an exact rational."""
        total, firsts = self.next_counts(done, human)
        k = firsts.get(bit, 0)
        return Fraction(k, total) if k else Fraction(0)

    def distribution(self, done: DoneSet, human: int | None = None) -> dict[int, float]:
        """The next-step distribution {step bit: probability} at ``done`` ({} once g is
        complete or when D has no completion)."""
        if self.fast is not None:
            return {b: self.pi(b, done) for b in self.enabled(done)}
        total, firsts = self.next_counts(done, human)
        return {b: k / total for b, k in sorted(firsts.items())}

    def support(self, done: DoneSet, human: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The next-step distribution as arrays (bits, probabilities), cached per D."""
        key = self._key(done, human)
        got = self._dist.get(key)
        if got is None:
            d = self.distribution(DoneSet(key[0]), key[1])
            got = (np.fromiter(d, np.intp, len(d)), np.fromiter(d.values(), float, len(d)))
            if len(self._dist) >= _CACHE_LIMIT:
                self._dist.clear()
            self._dist[key] = got
        return got

    def is_valid(self, sequence: Sequence[int]) -> bool:
        """Whether a sequence of step bits is a complete linearization of g."""
        done = 0
        for b in sequence:
            if b not in self.enabled(done):
                return False
            done |= 1 << b
        return self.is_complete(done)


class PolicyBank:
    """All goals of a domain over one step vocabulary."""

    def __init__(self, goals: GoalSet, vocab: StepVocab) -> None:
        self.vocab = vocab
        self.goals: tuple[GoalBank, ...] = tuple(GoalBank(g, vocab) for g in goals.goals)
        self.names: tuple[str, ...] = tuple(g.name for g in self.goals)
        # step bit -> the goals that contain it (every other goal gives it pi = 0)
        self._owners: dict[int, tuple[int, ...]] = {}
        for i, g in enumerate(self.goals):
            for b in g.bits:
                self._owners[b] = self._owners.get(b, ()) + (i,)

    def likelihood(self, bit: int, done: DoneSet, human: int | None = None) -> np.ndarray:
        """pi_g(s | D) for every goal g, as one vector (Eq. 2's likelihood); ``human``:
        the steps of ``done`` that the human did (None: not known, see ``GoalBank._key``)."""
        out = np.zeros(len(self.goals))
        rem = ~done
        if not (rem >> bit) & 1:
            return out
        for i in self._owners.get(bit, ()):
            g = self.goals[i]
            fast = g.fast
            if fast is None:
                out[i] = g.pi(bit, done, human)
                continue
            pred, ratios = fast[bit]
            if pred & rem:
                continue
            p = 1.0
            for child, clique in ratios:
                p *= (child & rem).bit_count() / (clique & rem).bit_count()
            out[i] = p
        return out

    def mixture(self, done: DoneSet, weights: np.ndarray, human: int | None = None) -> np.ndarray:
        """sum_g w_g pi_g(. | D) as a dense vector over the step vocabulary."""
        out = np.zeros(len(self.vocab))
        for i in np.flatnonzero(weights):
            bits, probs = self.goals[i].support(done, human)
            out[bits] += weights[i] * probs
        return out

    def finished(self, done: DoneSet) -> np.ndarray:
        """Per goal, whether it is complete at ``done`` (it then explains no human step)."""
        return np.array([g.is_complete(done) for g in self.goals], bool)

    def __len__(self) -> int:
        return len(self.goals)

    def __getitem__(self, name: str) -> GoalBank:
        for g in self.goals:
            if g.name == name:
                return g
        raise KeyError(name)

    def index(self, name: str) -> int:
        return self.names.index(name)


def build_bank(goals: GoalSet, steps: Iterable[str] = ()) -> PolicyBank:
    """A bank whose vocabulary is the goals' steps plus any extra ``steps``."""
    all_steps = [s for g in goals.goals for s in g.steps] + list(steps)
    return PolicyBank(goals, StepVocab(all_steps))
