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
