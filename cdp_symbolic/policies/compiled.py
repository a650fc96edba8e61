"""A goal's CC-HTN compiled onto step bits, with exact completion counts (SPEC §2).

The done-set ``D`` is an ``int`` over the domain's step vocabulary, and ``human`` the
part of it that the human did (the rest is the robot's). :class:`Completions` counts
the *distinct completions* of ``D``: keep R(D), the resolutions of g's choices whose
steps include the most steps of D (a step in one alternative commits to it; the steps
outside every kept resolution are extra); prune them of D's steps; in a
non-interleaving clique a child in which the human has done some but not all steps
is finished before any other child (robot steps start no block). ``C_g(D)`` is the
number of distinct linearizations of these pruned networks, ``pi_g(s | D)`` the share
of them that start with s.

Two resolutions can give the same sequence only where they differ in alternatives
that D has finished; they then differ only in which blocks the human has started.
So each node's remaining words are counted by length in two classes: those that some
kept resolution gives with *no* human step in the node (``untouched``), and all of
them (``every``). A chain or a clique multiplies its children's words (each child's
word is the projection of the node's word onto its steps, so distinct words stay
distinct), a choice adds its kept alternatives (their non-empty words share no step;
the empty word counts once), and a non-interleaving clique orders its non-empty
blocks: ``k!`` orders when every block may be unstarted, ``(k - 1)!`` when one block
can only be the human's started one (it goes first), none for two.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb, factorial

from cdp_symbolic.htn.model import Node, NodeKind

Poly = dict[int, int]  # remaining length -> number of distinct words
Lang = tuple[Poly, Poly]  # (untouched, every): see the module docstring


@dataclass(frozen=True, slots=True)
class CNode:
    """A CC-HTN node over step bits; ``mask`` holds the bits of its subtree;
    ``has_choice`` / ``has_block``: a choice / a non-interleaving clique in it."""

    kind: NodeKind
    mask: int
    children: tuple[CNode, ...] = ()
    bit: int = -1
    interleave: bool = True
    has_choice: bool = False
    has_block: bool = False


def compile_node(node: Node, index: dict[str, int]) -> CNode:
    """Map step names to bits (``index``) recursively."""
    if node.kind is NodeKind.STEP:
        b = index[str(node.step)]
        return CNode(NodeKind.STEP, 1 << b, bit=b)
    kids = tuple(compile_node(c, index) for c in node.children)
    mask = 0
    for k in kids:
        mask |= k.mask
    block = node.kind is NodeKind.CLIQUE and not node.interleave
    return CNode(
        node.kind,
        mask,
        kids,
        interleave=node.interleave,
        has_choice=node.kind is NodeKind.CHOICE or any(k.has_choice for k in kids),
        has_block=block or any(k.has_block for k in kids),
    )


# -- R(D): the resolutions that include the most steps of D -----------------------
def hits(n: CNode, done: int) -> int:
    """The most steps of ``done`` that one resolution of ``n``'s choices includes."""
    if not n.has_choice:
        return (n.mask & done).bit_count()
    if n.kind is NodeKind.CHOICE:
        return max(hits(c, done) for c in n.children)
    return sum(hits(c, done) for c in n.children)


def kept(n: CNode, done: int) -> list[CNode]:
    """The alternatives of choice ``n`` that R(D) keeps (those with the most hits)."""
    h = [hits(c, done) for c in n.children]
    top = max(h)
    return [c for c, x in zip(n.children, h, strict=True) if x == top]


def complete(n: CNode, done: int) -> bool:
    """Some resolution in R(D) has all its steps (of ``n``) in ``done``."""
    if not n.has_choice:
        return not n.mask & ~done
    if n.kind is NodeKind.CHOICE:
        return any(complete(c, done) for c in kept(n, done))
    return all(complete(c, done) for c in n.children)


# -- polynomial arithmetic over remaining lengths -----------------------------------
def _conv(a: Poly, b: Poly, multinomial: bool) -> Poly:
    """Words of two step-disjoint parts put together: concatenated, or interleaved
    (``multinomial``: every shuffle)."""
    out: Poly = {}
    for la, ca in a.items():
        for lb, cb in b.items():
            w = ca * cb * (comb(la + lb, la) if multinomial else 1)
            out[la + lb] = out.get(la + lb, 0) + w
    return out


def _conv2(a: Poly, t: Poly, ca: Poly, ct: Poly, multinomial: bool) -> tuple[Poly, Poly]:
    """:func:`_conv` of (untouched, every) pairs, computed once when both sides' two
    parts are one object."""
    if a is t and ca is ct:
        out = _conv(t, ct, multinomial)
        return out, out
    return _conv(a, ca, multinomial), _conv(t, ct, multinomial)


def _shift(a: Poly, by: int) -> Poly:
    return {ln + by: c for ln, c in a.items()}


def count_simple(n: CNode, done: int, human: int = -1) -> tuple[int, int]:
    """(remaining length, count) of a choice-free subtree; ``human`` (default: all of
    ``done``) decides which blocks of its non-interleaving cliques are started."""
    if n.kind is NodeKind.STEP:
        return (0, 1) if n.mask & done else (1, 1)
    total, cnt = 0, 1
    if n.kind is NodeKind.CHAIN or n.interleave:
        for c in n.children:
            ln, k = count_simple(c, done, human)
            total += ln
            cnt *= k * (comb(total, ln) if n.kind is NodeKind.CLIQUE else 1)
        return total, cnt
    blocks = started = 0
    for c in n.children:
        ln, k = count_simple(c, done, human)
        total += ln
        cnt *= k
        if ln:
            blocks += 1
            started += bool(c.mask & done & human)
    if started > 1:
        return total, 0
    return total, cnt * factorial(blocks - started)


# -- the distinct completions of one done-set -------------------------------------------
class Completions:
    """The distinct completions of done-set ``done`` (``human``: the steps the human
    did) in a goal's network, by node (memoised): :meth:`lang` counts a node's words,
    :meth:`firsts` those that start with each step."""

    __slots__ = ("done", "human", "_memo", "_kept")

    def __init__(self, done: int, human: int) -> None:
        self.done = done
        self.human = human & done
        self._memo: dict[int, Lang] = {}
        self._kept: dict[int, list[CNode]] = {}

    def kept(self, n: CNode) -> list[CNode]:
        """:func:`kept`, memoised."""
        got = self._kept.get(id(n))
        if got is None:
            got = self._kept[id(n)] = kept(n, self.done)
        return got

    def lang(self, n: CNode) -> Lang:
        """(untouched, every) remaining words of ``n`` by length."""
        key = id(n)
        got = self._memo.get(key)
        if got is None:
            got = self._memo[key] = self._lang(n)
        return got

    def _lang(self, n: CNode) -> Lang:
        done = self.done
        if not n.has_choice:  # one resolution: its count, touched iff a human step is in it
            ln, k = count_simple(n, done, self.human)
            every = {ln: k} if k else {}
            return ({} if n.mask & self.human else every), every
        if n.kind is NodeKind.CHOICE:
            untouched: Poly = {}
            every = {}
            for c in self.kept(n):
                ca, ct = self.lang(c)
                for src, dst in ((ca, untouched), (ct, every)):
                    for ln, k in src.items():
                        if k:
                            dst[ln] = 1 if ln == 0 else dst.get(ln, 0) + k
            return untouched, every
        if n.kind is NodeKind.CHAIN or n.interleave:
            multi = n.kind is NodeKind.CLIQUE
            ua = ut = {0: 1}  # the same object while no human step is met (the usual case)
            for c in n.children:
                ca, ct = self.lang(c)
                ua, ut = _conv2(ua, ut, ca, ct, multi)
            return ua, ut
        return self._blocks(n)

    def _blocks(self, n: CNode) -> Lang:
        """A non-interleaving clique: its children's words as blocks in a valid order."""
        # every: (length, non-empty blocks, blocks that can only be started) -> words
        every: dict[tuple[int, int, int], int] = {(0, 0, 0): 1}
        untouched: dict[tuple[int, int], int] = {(0, 0): 1}
        for c in n.children:
            ca, ct = self.lang(c)
            nxt: dict[tuple[int, int, int], int] = {}
            for (ln, k, st), cnt in every.items():
                for lc, wc in ct.items():
                    if lc == 0:
                        nxt[ln, k, st] = nxt.get((ln, k, st), 0) + cnt * wc
                        continue
                    free = ca.get(lc, 0)
                    if free:
                        key = (ln + lc, k + 1, st)
                        nxt[key] = nxt.get(key, 0) + cnt * free
                    if wc > free and st == 0:
                        key = (ln + lc, k + 1, 1)
                        nxt[key] = nxt.get(key, 0) + cnt * (wc - free)
            every = nxt
            nu: dict[tuple[int, int], int] = {}
            for (ln, k), cnt in untouched.items():
                for lc, wc in ca.items():
                    key = (ln + lc, k + (1 if lc else 0))
                    nu[key] = nu.get(key, 0) + cnt * wc
            untouched = nu
        ut: Poly = {}
        for (ln, k, st), cnt in every.items():
            ut[ln] = ut.get(ln, 0) + cnt * factorial(k - st)
        ua: Poly = {}
        for (ln, k), cnt in untouched.items():
            ua[ln] = ua.get(ln, 0) + cnt * factorial(k)
        return _prune(ua), _prune(ut)

    def firsts(self, n: CNode) -> dict[int, Poly]:
        """Per step bit s: the words of ``n`` by length that start with s (steps that
        start none are left out). Whether such a word touches the human's steps never
        matters: where it counts, in a non-interleaving clique, its block goes first."""
        if n.kind is NodeKind.STEP:
            return {} if n.mask & self.done else {n.bit: {1: 1}}
        if n.kind is NodeKind.CHOICE:
            out: dict[int, Poly] = {}
            for c in self.kept(n):
                out.update(self.firsts(c))
            return out
        kids = n.children
        every = [self.lang(c)[1] for c in kids]
        out = {}
        if n.kind is NodeKind.CHAIN:
            before = 1  # the children before j have nothing left
            for j, c in enumerate(kids):
                sub = self.firsts(c)
                if sub:
                    rest = {0: before}
                    for ct in every[j + 1 :]:
                        rest = _conv(rest, ct, False)
                    for b, ft in sub.items():
                        out[b] = _conv(ft, rest, False)
                before *= every[j].get(0, 0)
                if not before:
                    break
            return out
        for j, c in enumerate(kids):
            sub = self.firsts(c)
            if not sub:
                continue
            if n.interleave:  # s first, the rest of child j's word shuffled with the others
                rest = {0: 1}
                for ct in every[:j] + every[j + 1 :]:
                    rest = _conv(rest, ct, True)
                for b, ft in sub.items():
                    out[b] = _shift(_conv(_shift(ft, -1), rest, True), 1)
                continue
            # child j's block first; every other block must be one that may be unstarted
            blocks: dict[tuple[int, int], int] = {(0, 0): 1}
            for i, c2 in enumerate(kids):
                if i != j:
                    ca, ct = self.lang(c2)
                    free = {ln: k for ln, k in ca.items() if ln} | ({0: ct[0]} if ct.get(0) else {})
                    blocks = _blocks_step(blocks, free)
            for b, ft in sub.items():
                out[b] = _after(ft, blocks)
        return out


def _blocks_step(acc: dict[tuple[int, int], int], words: Poly) -> dict[tuple[int, int], int]:
    out: dict[tuple[int, int], int] = {}
    for (ln, k), cnt in acc.items():
        for lc, wc in words.items():
            key = (ln + lc, k + (1 if lc else 0))
            out[key] = out.get(key, 0) + cnt * wc
    return out


def _after(head: Poly, rest: dict[tuple[int, int], int]) -> Poly:
    """``head`` words as the first block, then the ``k`` other blocks in any order."""
    out: Poly = {}
    for lh, ch in head.items():
        for (ln, k), cnt in rest.items():
            out[lh + ln] = out.get(lh + ln, 0) + ch * cnt * factorial(k)
    return _prune(out)


def _prune(p: Poly) -> Poly:
    return {ln: c for ln, c in p.items() if c}


def count_poly(n: CNode, done: int, human: int = -1) -> Poly:
    """Distinct completions of ``done`` in ``n`` by remaining length (SPEC §2);
    ``human`` defaults to all of ``done`` (a human-only history)."""
    return Completions(done, human).lang(n)[1]
