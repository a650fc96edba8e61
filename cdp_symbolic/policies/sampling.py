"""Exactly uniform sampling and limited enumeration of a goal's linearizations.

Choice-free networks are sampled structurally (a uniform shuffle of child labels is a
uniform interleaving); networks with choices step by step with exact integer draws,
``P(s)`` = (completions of D that start with s) / ``C_g(D)`` (SPEC §2; at a prefix
set ``C_g(D + {s}) / C_g(D)``). Randomness only from the passed Generator.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from cdp_symbolic.htn.model import NodeKind
from cdp_symbolic.policies.bank import GoalBank
from cdp_symbolic.policies.compiled import CNode


def randbelow(rng: np.random.Generator, n: int) -> int:
    """A uniform integer in [0, n), exact for arbitrarily large ``n`` (rejection)."""
    if n <= 0:
        raise ValueError("randbelow needs n > 0")
    if n < (1 << 62):
        return int(rng.integers(0, n))
    k = n.bit_length()
    nbytes = (k + 7) // 8
    while True:
        r = int.from_bytes(rng.bytes(nbytes), "little") >> (8 * nbytes - k)
        if r < n:
            return r


def _structural(n: CNode, rng: np.random.Generator) -> list[int]:
    if n.kind is NodeKind.STEP:
        return [n.bit]
    parts = [_structural(c, rng) for c in n.children]
    if n.kind is NodeKind.CHAIN:
        return [b for p in parts for b in p]
    if not n.interleave:
        order = rng.permutation(len(parts))
        return [b for i in order for b in parts[i]]
    labels = rng.permutation(np.repeat(np.arange(len(parts)), [len(p) for p in parts]))
    pos = [0] * len(parts)
    out = []
    for lab in labels:
        out.append(parts[lab][pos[lab]])
        pos[lab] += 1
    return out


def sample_sequence(bank: GoalBank, rng: np.random.Generator, done: int = 0) -> list[int]:
    """One linearization (step bits) drawn uniformly from those consistent with ``done``."""
    if done == 0 and not bank.root.has_choice:
        return _structural(bank.root, rng)
    out: list[int] = []
    while not bank.is_complete(done):
        total, firsts = bank.next_counts(done)  # completions of D by first step (exact)
        if not total:
            raise ValueError("the done-set has no completion in this goal")
        r = randbelow(rng, total)
        pick = -1
        for bit, c in sorted(firsts.items()):
            pick = bit
            if r < c:
                break
            r -= c
        out.append(pick)
        done |= 1 << pick
    return out


def sample_steps(bank: GoalBank, rng: np.random.Generator, n: int) -> list[list[str]]:
    """``n`` uniform linearizations as step names."""
    names = bank.vocab.steps
    return [[names[b] for b in sample_sequence(bank, rng)] for _ in range(n)]


def enumerate_sequences(
    bank: GoalBank, limit: int | None = None, done: int = 0
) -> Iterator[tuple[int, ...]]:
    """Every linearization consistent with ``done``, depth first, at most ``limit``."""
    produced = 0
    stack: list[tuple[int, tuple[int, ...]]] = [(done, ())]
    while stack:
        d, prefix = stack.pop()
        if bank.is_complete(d):
            yield prefix
            produced += 1
            if limit is not None and produced >= limit:
                return
            continue
        for b in reversed(bank.enabled(d)):
            stack.append((d | (1 << b), prefix + (b,)))
