"""A goal's CC-HTN compiled onto step bits, with exact linearization counts (SPEC §2).

The done-set ``D`` is an ``int`` over the domain's step vocabulary. ``count(D)`` is
``C_g(D)``: the number of linearizations of g's network restricted to its steps not
in ``D``. Chains multiply, interleaving cliques multiply by a multinomial,
non-interleaving cliques by the factorial of the blocks still to order (a block
already started must be finished first), choices add over the alternatives still
consistent with ``D``: doing a step of an alternative commits to it; if steps of
several alternatives are done (a robot's doing), any of those may be completed and
the others' steps count as extra.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb, factorial

from cdp_symbolic.htn.model import Node, NodeKind

Poly = dict[int, int]  # remaining length -> number of linearizations


@dataclass(frozen=True, slots=True)
class CNode:
    """A CC-HTN node over step bits; ``mask`` holds the bits of its subtree."""

    kind: NodeKind
    mask: int
    children: tuple[CNode, ...] = ()
    bit: int = -1
    interleave: bool = True
    has_choice: bool = False


def compile_node(node: Node, index: dict[str, int]) -> CNode:
    """Map step names to bits (``index``) recursively."""
    if node.kind is NodeKind.STEP:
        b = index[str(node.step)]
        return CNode(NodeKind.STEP, 1 << b, bit=b)
    kids = tuple(compile_node(c, index) for c in node.children)
    mask = 0
    for k in kids:
        mask |= k.mask
    return CNode(
        node.kind,
        mask,
        kids,
        interleave=node.interleave,
        has_choice=node.kind is NodeKind.CHOICE or any(k.has_choice for k in kids),
    )


def _in_progress(c: CNode, done: int) -> bool:
    """A block already started and not finished (for choices: of the committed branch)."""
    if not c.mask & done:
        return False
    if not c.has_choice:
        return bool(c.mask & ~done)
    lengths = count_poly(c, done)
    return bool(lengths) and all(ln > 0 for ln in lengths)


def count_simple(n: CNode, done: int) -> tuple[int, int]:
    """(remaining length, count) of a choice-free subtree."""
    if n.kind is NodeKind.STEP:
        return (0, 1) if n.mask & done else (1, 1)
    total, cnt = 0, 1
    if n.kind is NodeKind.CHAIN:
        for c in n.children:
            ln, k = count_simple(c, done)
            total += ln
            cnt *= k
        return total, cnt
    if n.interleave:
        for c in n.children:
            ln, k = count_simple(c, done)
            total += ln
            cnt *= k * comb(total, ln)
        return total, cnt
    started = free = 0
    for c in n.children:
        ln, k = count_simple(c, done)
        total += ln
        cnt *= k
        if ln:
            if _in_progress(c, done):
                started += 1
            else:
                free += 1
    return total, cnt * factorial(started) * factorial(free)


def _conv(a: Poly, b: Poly, multinomial: bool) -> Poly:
    out: Poly = {}
    for la, ca in a.items():
        for lb, cb in b.items():
            w = ca * cb * (comb(la + lb, la) if multinomial else 1)
            out[la + lb] = out.get(la + lb, 0) + w
    return out


def count_poly(n: CNode, done: int) -> Poly:
    """Linearization counts by remaining length (choices make the length vary)."""
    if not n.has_choice:
        ln, k = count_simple(n, done)
        return {ln: k}
    if n.kind is NodeKind.CHOICE:
        committed = [c for c in n.children if c.mask & done]
        out: Poly = {}
        for c in committed or n.children:
            for ln, k in count_poly(c, done).items():
                out[ln] = out.get(ln, 0) + k
        return out
    if n.kind is NodeKind.CHAIN or n.interleave:
        acc: Poly = {0: 1}
        for c in n.children:
            acc = _conv(acc, count_poly(c, done), n.kind is NodeKind.CLIQUE)
        return acc
    # non-interleaving clique: track (length, number of free non-empty blocks)
    started_poly: Poly = {0: 1}
    started = 0
    free: dict[tuple[int, int], int] = {(0, 0): 1}
    for c in n.children:
        p = count_poly(c, done)
        if c.mask & done and p and all(ln > 0 for ln in p):
            started += 1
            started_poly = _conv(started_poly, p, False)
            continue
        nxt: dict[tuple[int, int], int] = {}
        for (ln, kb), cnt in free.items():
            for lc, cc in p.items():
                key = (ln + lc, kb + (1 if lc else 0))
                nxt[key] = nxt.get(key, 0) + cnt * cc
        free = nxt
    flat: Poly = {}
    for (ln, kb), cnt in free.items():
        flat[ln] = flat.get(ln, 0) + cnt * factorial(kb)
    return {ln: k * factorial(started) for ln, k in _conv(started_poly, flat, False).items()}


def enabled_bits(n: CNode, done: int) -> list[int]:
    """Steps that can come next: not done, all of their g-predecessors done."""
    if n.kind is NodeKind.STEP:
        return [] if n.mask & done else [n.bit]
    if n.kind is NodeKind.CHAIN:
        for c in n.children:
            if c.mask & ~done and not (c.has_choice and 0 in count_poly(c, done)):
                return enabled_bits(c, done)
        return []
    kids = list(n.children)
    if n.kind is NodeKind.CHOICE:
        kids = [c for c in kids if c.mask & done] or kids
    elif not n.interleave:
        started = [c for c in kids if _in_progress(c, done)]
        kids = started or kids
    return [b for c in kids for b in enabled_bits(c, done)]
