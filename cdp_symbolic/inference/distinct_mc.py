"""Monte Carlo estimates of passive identification, for domains the exact pass refuses.

The quantities are those of :mod:`cdp_symbolic.inference.distinct`, estimated from
``samples`` exactly uniform linearizations per goal (``policies.sampling``):

- ``E[T_id]``: the sample mean with a 95 % normal interval, mean +- 1.96 se;
- ``P(T_id < |g|)`` and each revealing step's mass: Wilson 95 % intervals;
- wcd: the longest common prefix among the *sampled* sequences of two goals. It is a
  lower bound on the exact wcd (a longer common prefix may sit in an unsampled
  linearization), and so is ``wcd_max``.

Along a sampled sequence the candidate set L shrinks exactly as in the exact pass: a
goal g' of L stays iff ``pi_g'(s | D) > 0``. Randomness only from the passed Generator;
goal i draws from the i-th child of ``rng.spawn``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from math import sqrt

import numpy as np

from cdp_symbolic.inference.distinct import expected_length, most_ambiguous, wcd_max
from cdp_symbolic.policies.bank import PolicyBank
from cdp_symbolic.policies.sampling import sample_sequence

#: Sequences drawn per goal when the command falls back (``--samples``).
SAMPLES = 2_000
Z95 = 1.959963984540054


@dataclass(frozen=True, slots=True)
class Interval:
    """A point estimate with its 95 % confidence interval."""

    mean: float
    low: float
    high: float

    def contains(self, x: float, tol: float = 1e-12) -> bool:
        return self.low - tol <= x <= self.high + tol


def mean_interval(xs: Sequence[float]) -> Interval:
    """mean +- 1.96 standard errors (sample standard deviation, ddof = 1)."""
    a = np.asarray(xs, dtype=float)
    m = float(a.mean())
    se = float(a.std(ddof=1)) / sqrt(len(a)) if len(a) > 1 else 0.0
    return Interval(m, m - Z95 * se, m + Z95 * se)


def wilson(hits: int, n: int) -> Interval:
    """The Wilson score interval for a proportion ``hits / n`` at 95 %."""
    p = hits / n
    z2 = Z95 * Z95
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = Z95 * sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    low = 0.0 if hits == 0 else max(0.0, centre - half)
    return Interval(p, low, 1.0 if hits == n else min(1.0, centre + half))


@dataclass(frozen=True, slots=True)
class GoalEstimate:
    """One goal's passive identification, estimated from its samples."""

    name: str
    expected_length: float
    expected_id_steps: Interval
    p_identified_before_end: Interval
    revealing: dict[str, Interval]

    @property
    def ratio(self) -> float:
        return self.expected_id_steps.mean / self.expected_length if self.expected_length else 0.0


@dataclass(frozen=True, slots=True)
class SampledDistinctiveness:
    """wcd lower bounds with witnesses, and every goal's estimated identification."""

    goals: tuple[str, ...]
    wcd: tuple[tuple[int, ...], ...]  # off the diagonal: lower bounds
    witness: dict[tuple[int, int], tuple[str, ...]]
    identification: tuple[GoalEstimate, ...]
    samples: int

    @property
    def wcd_max(self) -> int:
        """A lower bound on the domain's wcd."""
        return wcd_max(self.wcd)

    def most_ambiguous(self, k: int = 3) -> list[tuple[int, int]]:
        return most_ambiguous(self.wcd, k)


def _t_id(bank: PolicyBank, cand: np.ndarray, me: int, seq: Sequence[int]) -> int | None:
    """The step count at which only ``me`` (a position in ``cand``) is left, or None."""
    if len(cand) == 1:
        return 0
    alive = np.ones(len(cand), dtype=bool)
    done = 0
    for t, bit in enumerate(seq, 1):
        alive &= bank.likelihood(bit, done, done)[cand] > 0  # a solo human's sequence
        done |= 1 << bit
        if alive.sum() == 1:
            return t
    return None


def sampled_distinctiveness(
    bank: PolicyBank,
    rng: np.random.Generator,
    goals: Sequence[int] | None = None,
    samples: int = SAMPLES,
) -> SampledDistinctiveness:
    """Estimates of every quantity of ``distinct.distinctiveness`` from ``samples``
    uniform linearizations per goal of ``goals`` (default: all)."""
    if samples < 1:
        raise ValueError("sampled_distinctiveness needs samples >= 1")
    idx = tuple(range(len(bank))) if goals is None else tuple(goals)
    cand = np.array(idx, dtype=int)
    steps = bank.vocab.steps
    gens = rng.spawn(len(idx))
    drawn: list[list[tuple[int, ...]]] = []
    ident = []
    for a, (i, gen) in enumerate(zip(idx, gens, strict=True)):
        g = bank.goals[i]
        seqs = [tuple(sample_sequence(g, gen)) for _ in range(samples)]
        drawn.append(seqs)
        times, before, reveal = [], 0, {}
        for seq in seqs:
            t = _t_id(bank, cand, a, seq)
            if t is None:
                times.append(len(seq))
                continue
            times.append(t)
            before += t < len(seq)
            if t > 0:
                reveal[seq[t - 1]] = reveal.get(seq[t - 1], 0) + 1
        order = sorted(reveal.items(), key=lambda x: (-x[1], steps[x[0]]))
        ident.append(
            GoalEstimate(
                g.name,
                float(expected_length(g)),
                mean_interval(times),
                wilson(before, samples),
                {steps[s]: wilson(c, samples) for s, c in order},
            )
        )
    wcd, witness = _sampled_wcd(bank, idx, drawn)
    return SampledDistinctiveness(
        tuple(bank.names[i] for i in idx), wcd, witness, tuple(ident), samples
    )


def _sampled_wcd(
    bank: PolicyBank, idx: Sequence[int], drawn: list[list[tuple[int, ...]]]
) -> tuple[tuple[tuple[int, ...], ...], dict[tuple[int, int], tuple[str, ...]]]:
    """Longest common prefixes among the sampled sequences, level by level: only the
    prefixes shared by two goals or more go on to the next level."""
    k = len(idx)
    steps = bank.vocab.steps
    wcd = [[bank.goals[idx[a]].max_length if a == b else 0 for b in range(k)] for a in range(k)]
    witness: dict[tuple[int, int], tuple[str, ...]] = {
        (a, b): () for a in range(k) for b in range(a + 1, k)
    }
    live = [(a, s) for a in range(k) for s in sorted(set(drawn[a]))]
    t = 0
    while live:
        t += 1
        owners: dict[tuple[int, ...], int] = {}
        for a, s in live:
            if len(s) >= t:
                owners[s[:t]] = owners.get(s[:t], 0) | (1 << a)
        shared = {p: m for p, m in owners.items() if m & (m - 1)}
        for p in sorted(shared, key=lambda p: [steps[b] for b in p], reverse=True):
            members = [a for a in range(k) if shared[p] >> a & 1]
            for x, a in enumerate(members):  # lexicographically least prefix wins: last
                for b in members[x + 1 :]:
                    wcd[a][b] = wcd[b][a] = t
                    witness[(a, b)] = tuple(steps[s] for s in p)
        live = [(a, s) for a, s in live if len(s) >= t and s[:t] in shared]
    return tuple(tuple(r) for r in wcd), witness
