"""Brute-force reference semantics of CC-HTNs: the language of every node as a set."""

from __future__ import annotations

from itertools import permutations

from cdp_symbolic.htn.model import Node, NodeKind


def shuffle(a: tuple[str, ...], b: tuple[str, ...]) -> set[tuple[str, ...]]:
    if not a:
        return {b}
    if not b:
        return {a}
    return {(a[0], *r) for r in shuffle(a[1:], b)} | {(b[0], *r) for r in shuffle(a, b[1:])}


def language(n: Node) -> set[tuple[str, ...]]:
    """Every linearization of ``n``, by direct construction (no counting tricks)."""
    if n.kind is NodeKind.STEP:
        return {(str(n.step),)}
    langs = [language(c) for c in n.children]
    if n.kind is NodeKind.CHOICE:
        return set().union(*langs)
    if n.kind is NodeKind.CHAIN:
        acc = {()}
        for lang in langs:
            acc = {x + y for x in acc for y in lang}
        return acc
    if not n.interleave:
        out = set()
        for order in permutations(range(len(langs))):
            acc = {()}
            for i in order:
                acc = {x + y for x in acc for y in langs[i]}
            out |= acc
        return out
    acc = {()}
    for lang in langs:
        acc = {z for x in acc for y in lang for z in shuffle(x, y)}
    return acc


def completions(lang: set[tuple[str, ...]], prefix: tuple[str, ...]) -> int:
    k = len(prefix)
    return sum(1 for s in lang if s[:k] == prefix)


def restricted(lang: set[tuple[str, ...]], done: set[str]) -> set[tuple[str, ...]]:
    """The linearizations with the done steps removed (restriction semantics)."""
    return {tuple(x for x in s if x not in done) for s in lang}


# -- SPEC §2's completions of a done-set that robot steps reach, by enumeration ---------
def resolutions(n: Node) -> list[Node]:
    """Every choice-free network obtained by keeping one child of each choice."""
    if n.kind is NodeKind.STEP:
        return [n]
    if n.kind is NodeKind.CHOICE:
        return [r for c in n.children for r in resolutions(c)]
    out: list[Node] = [Node(n.kind, children=(), interleave=n.interleave)]
    for c in n.children:
        out = [
            Node(n.kind, children=(*r.children, rc), interleave=n.interleave)
            for r in out
            for rc in resolutions(c)
        ]
    return out


def _blocks_ok(net: Node, word: tuple[str, ...], done: set[str], human: set[str]) -> bool:
    """Every child of a non-interleaving clique in which the human did some but not all
    steps comes, with its remaining steps, before any other child of that clique."""
    pos = {s: i for i, s in enumerate(word)}
    for n in net.walk():
        if n.kind is not NodeKind.CLIQUE or n.interleave:
            continue
        for c in n.children:
            own = set(c.steps())
            left = own - done
            if not (own & human) or not left:
                continue
            others = {s for o in n.children if o is not c for s in o.steps()} - done
            if others and max(pos[s] for s in left) > min(pos[s] for s in others):
                return False
    return True


def joint_completions(
    net: Node, done: set[str], human: set[str]
) -> tuple[bool, set[tuple[str, ...]]]:
    """(complete, the distinct completions of ``done``): R(D) = the resolutions with the
    most steps of ``done``; complete when one of them is all done; else the words of the
    kept resolutions restricted to the steps not done that obey the block rule."""
    res = resolutions(net)
    hits = [len(set(r.steps()) & done) for r in res]
    keep = [r for r, h in zip(res, hits, strict=True) if h == max(hits)]
    if any(set(r.steps()) <= done for r in keep):
        return True, {()}
    out: set[tuple[str, ...]] = set()
    for r in keep:
        for w in restricted(language(r), done):
            if _blocks_ok(r, w, done, human):
                out.add(w)
    return False, out
