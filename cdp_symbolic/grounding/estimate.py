"""Bounds checked before and while grounding: the ground-action estimate and the mask bytes.

:func:`estimate_ground_actions` bounds a schema's ground actions without
instantiating them, so a domain that would ground into too many is refused at once
(:func:`check_size`); :func:`check_mask_bytes` bounds the bitmasks' memory.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.grounding.schema import Literal, Schema, ground_atom
from cdp_symbolic.pddl.progress import size_text

# Refuse to ground past this many (estimated) ground actions. A ground action costs
# about 1-2 kB while grounding (more with many atoms: its masks have one bit an atom),
# so the default stays well inside a 2 GB address space and a few seconds a
# 100,000 actions; raise it with ``max_ground_actions=`` or ``--max-ground-actions``.
DEFAULT_MAX_GROUND_ACTIONS = 1_000_000
# The bitmasks of the ground actions, summed, may take at most this many bytes (a mask
# is as wide as its highest atom index): the memory bound the action count cannot give.
MAX_MASK_BYTES = 600_000_000


def matching(lit: Literal, facts: list[tuple[str, ...]]) -> Iterator[dict[int, str]]:
    """Parameter values of the static atoms that fit ``lit``'s constants and repeats."""
    for args in facts:
        if len(args) != len(lit[2]):
            continue
        values: dict[int, str] = {}
        for (kind, ref), arg in zip(lit[2], args, strict=True):
            if kind == "o" and ref != arg or kind == "p" and values.setdefault(ref, arg) != arg:
                break
        else:
            yield values


def estimate_ground_actions(
    schema: Schema, static_facts: dict[str, list[tuple[str, ...]]], static_preds: set[str]
) -> int:
    """An upper bound on the schema's ground actions, without instantiating them.

    Each parameter keeps the typed objects its one-parameter static preconditions
    allow; then disjoint groups of parameters that share a static precondition count
    as that precondition's matching atoms (the smallest groups first), the rest as
    the product of their candidates.
    """
    cands = [set(objs) for _, objs in schema.params]
    if any(lit[1] == "__false__" for lit in schema.pre):
        return 0
    groups: list[tuple[int, tuple[int, ...]]] = []
    static = [lit for lit in schema.pre if lit[0] and lit[1] in static_preds]
    for lit in sorted(static, key=lambda lit: len({t[1] for t in lit[2] if t[0] == "p"})):
        params = tuple(sorted({t[1] for t in lit[2] if t[0] == "p"}))
        rows = {
            tuple(v[j] for j in params)
            for v in matching(lit, static_facts.get(lit[1], []))
            if all(v[j] in cands[j] for j in params)
        }
        if len(params) == 1:
            cands[params[0]] &= {r[0] for r in rows}
        elif params:
            groups.append((len(rows), params))
        elif not rows:
            return 0  # a ground static precondition that is false
    covered: set[int] = set()
    total = 1
    for size, params in sorted(
        groups, key=lambda g: g[0] / math.prod(len(cands[j]) or 1 for j in g[1])
    ):
        if covered.isdisjoint(params):
            total *= min(size, math.prod(len(cands[j]) for j in params))
            covered.update(params)
    return total * math.prod(len(c) for j, c in enumerate(cands) if j not in covered)


def check_size(estimates: dict[str, int], limit: int) -> None:
    total = sum(estimates.values())
    if total <= limit:
        return
    name, worst = max(estimates.items(), key=lambda kv: (kv[1], kv[0]))
    raise CdpInputError(
        f"grounding would create up to {total:,} ground actions ({worst:,} of them from"
        f" action {name}), over the limit of {limit:,}",
        hint=f"raise it with --max-ground-actions {_round_up(total)}, or add static"
        f" preconditions (or types) that narrow action {name}'s parameters",
    )


def check_mask_bytes(
    candidates: list[Any], alive: list[bool], index: dict[str, int], static_preds: set[str]
) -> None:
    """Refuse before building a task whose bitmasks alone would exceed MAX_MASK_BYTES.

    A mask is a Python int as wide as its highest atom index, so many actions over
    many atoms cost actions x atoms / 8 bytes even though each names only a few atoms.
    """
    total = 0
    for i, (s, b, pos, neg, add) in enumerate(candidates):
        if alive[i]:
            dele = [ground_atom(p, a, b) for _, p, a in s.delete]
            for names in (pos, neg, add, dele):
                top = max((index.get(nm, -1) for nm in names), default=-1)
                total += 28 + 4 * (top // 30 + 1)  # CPython: 30-bit digits, 4 bytes each
    if total > MAX_MASK_BYTES:
        n_alive = sum(alive)
        raise CdpInputError(
            f"the ground task would need {size_text(total)} of bitmasks ({n_alive:,} ground"
            f" actions over {len(index):,} atoms), over the {size_text(MAX_MASK_BYTES)} limit",
            hint="use fewer objects, or static preconditions that rule out more actions",
        )


def _round_up(n: int) -> int:
    """A round number not below n (1,234,567 -> 2,000,000)."""
    scale = 10 ** (len(str(n)) - 1)
    return -(-n // scale) * scale
