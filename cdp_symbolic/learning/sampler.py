"""Batches of exactly uniform linearizations of one goal, as a padded int matrix.

Choice-free networks are sampled structurally for a whole batch at once: a chain
concatenates its children; an interleaving clique places its children's steps by a
uniformly permuted row of child labels (every interleaving equally likely); a
non-interleaving clique orders whole blocks by a uniform permutation. Networks with
a ``choice`` fall back to :func:`cdp_symbolic.policies.sampling.sample_sequence`
(exact integer draws), one sequence at a time.

:func:`sample_switching` draws a human who may change their mind (``cdp dataset
--switch-prob p``, docs/switching.md): it starts on one goal; before each of its
steps, while it has switched fewer than ``max_switches`` times, with probability p it
switches to a goal drawn uniformly from the *other* goals that can still be
completed given the done-set (:func:`completable`); then it takes its current goal's
next step with ``pi_g(s | D) = C_g(D + {s}) / C_g(D)`` (restriction semantics: steps
of g already done count as done for g), that is, it follows a uniform linearization
of the rest of its current goal. The sequence ends when the current goal is complete.
"""

from __future__ import annotations

import numpy as np

from cdp_symbolic.htn.model import NodeKind
from cdp_symbolic.policies.bank import GoalBank, PolicyBank
from cdp_symbolic.policies.compiled import CNode
from cdp_symbolic.policies.sampling import randbelow, sample_sequence
from cdp_symbolic.scenarios.collab import completable, switch_targets

# the switch-target rule lives with the simulated collaborator (scenarios.collab), one
# copy for ``cdp dataset --switch-prob`` and ``cdp eval --switch-prob``
__all__ = ["completable", "sample_batch", "sample_switching", "switching_batch"]


def _batch(n: CNode, rng: np.random.Generator, size: int) -> np.ndarray:
    """(size, len) step bits of ``size`` independent uniform linearizations of ``n``."""
    if n.kind is NodeKind.STEP:
        return np.full((size, 1), n.bit, dtype=np.int32)
    parts = [_batch(c, rng, size) for c in n.children]
    if n.kind is NodeKind.CHAIN or len(parts) == 1:
        return np.concatenate(parts, axis=1)
    lens = np.array([p.shape[1] for p in parts])
    total = int(lens.sum())
    if n.interleave:
        labels = rng.permuted(np.tile(np.repeat(np.arange(len(parts)), lens), (size, 1)), axis=1)
    else:
        order = rng.permuted(np.tile(np.arange(len(parts)), (size, 1)), axis=1)
        labels = np.repeat(order.ravel(), lens[order].ravel()).reshape(size, total)
    out = np.empty((size, total), dtype=np.int32)
    for i, p in enumerate(parts):
        # Boolean-mask assignment fills row by row, left to right: child i's steps
        # land in its label slots in their own order.
        out[labels == i] = p.ravel()
    return out


def sample_batch(
    goal: GoalBank, rng: np.random.Generator, size: int, pad: int
) -> tuple[np.ndarray, np.ndarray]:
    """``size`` uniform linearizations of ``goal``: (steps padded with ``pad``, lengths)."""
    if size <= 0:
        return np.empty((0, 0), dtype=np.int32), np.empty(0, dtype=np.int32)
    if not goal.root.has_choice:
        seqs = _batch(goal.root, rng, size)
        return seqs, np.full(size, seqs.shape[1], dtype=np.int32)
    rows = [sample_sequence(goal, rng) for _ in range(size)]
    lengths = np.array([len(r) for r in rows], dtype=np.int32)
    seqs = np.full((size, int(lengths.max())), pad, dtype=np.int32)
    for i, r in enumerate(rows):
        seqs[i, : len(r)] = r
    return seqs, lengths


def _next_step(goal: GoalBank, done: int, rng: np.random.Generator) -> int:
    """One step drawn with pi_g(s | D) = C_g(D + {s}) / C_g(D), exact integer draws."""
    # a human-only history: the human did all of D (SPEC §2)
    en = goal.enabled(done, done)
    counts = [goal.count(done | (1 << b), done | (1 << b)) for b in en]
    r = randbelow(rng, sum(counts))
    for bit, c in zip(en, counts, strict=True):
        if r < c:
            return bit
        r -= c
    return en[-1]


def sample_switching(
    bank: PolicyBank, start: int, rng: np.random.Generator, p: float, max_switches: int
) -> tuple[list[int], list[tuple[int, int]]]:
    """One sequence of a human who starts on goal ``start`` and may switch goal.

    Returns (step bits, switches); a switch ``(k, g)`` means goal g was taken up just
    before step k (0-based). The switch coin is tossed before every step while fewer
    than ``max_switches`` switches happened; heads with no other completable goal is
    no switch.
    """
    z, done = start, 0
    steps: list[int] = []
    switches: list[tuple[int, int]] = []
    while not bank.goals[z].is_complete(done):
        if len(switches) < max_switches and rng.random() < p:
            others = switch_targets(bank, z, done, done)
            if others:
                z = others[randbelow(rng, len(others))]
                switches.append((len(steps), z))
        bit = _next_step(bank.goals[z], done, rng)
        steps.append(bit)
        done |= 1 << bit
    return steps, switches


def switching_batch(
    bank: PolicyBank,
    start: int,
    rng: np.random.Generator,
    size: int,
    pad: int,
    p: float,
    max_switches: int,
) -> tuple[np.ndarray, np.ndarray, list[list[tuple[int, int]]]]:
    """``size`` :func:`sample_switching` sequences: (steps padded with ``pad``, lengths,
    switches per sequence)."""
    rows, switches = [], []
    for _ in range(size):
        r, sw = sample_switching(bank, start, rng, p, max_switches)
        rows.append(r)
        switches.append(sw)
    lengths = np.array([len(r) for r in rows], dtype=np.int32)
    seqs = np.full((size, int(lengths.max()) if size else 0), pad, dtype=np.int32)
    for i, r in enumerate(rows):
        seqs[i, : len(r)] = r
    return seqs, lengths, switches
