"""Precomputed CDP tables: M(s, {}) over the reachable done-set space (SPEC §4).

The space is the union over goals of the done-sets a human following that goal can
reach (the order ideals of its network). Below ``limit`` states it is enumerated
exactly; otherwise prefixes of ``samples`` uniformly drawn linearizations per goal are
scored, and the table says so.

For interleaving chain/clique goals (the bank's fast ``pi`` table) with a divergence
that is a multiple of TV (its ``tv_multiple``: ``tv``, ``l1``) both the enumeration and
the scores run in numpy over blocks of done-sets (:class:`Rows`,
:func:`agnostic_scores`); each score is computed with the same floating
operations, in the same order, as :func:`~cdp_symbolic.inference.cdp.score`, so the
table is bit-for-bit the one the per-state loop gives. Other goals and divergences
take that loop.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cdp_symbolic.grounding.task import iter_bits
from cdp_symbolic.inference.cdp import History, score
from cdp_symbolic.inference.divergence import DIVERGENCES
from cdp_symbolic.policies.bank import PolicyBank
from cdp_symbolic.policies.sampling import sample_sequence
from cdp_symbolic.reductions import row_dots
from cdp_symbolic.types import DoneSet

QUANTILE = 0.95


@dataclass(frozen=True, slots=True)
class CdpTable:
    """M(s, {}) per done-set, with how the states were chosen."""

    divergence: str
    theta: float
    exact: bool
    scores: dict[DoneSet, float]
    samples_per_goal: int = 0

    def cdps(self) -> dict[DoneSet, float]:
        return {s: m for s, m in self.scores.items() if m > self.theta}


Fast = dict[int, tuple[int, tuple[tuple[int, int], ...]]]
_BLOCK = 1024  # done-sets scored at once (a block's arrays stay in the caches)
_WORD = 64


def _fast(g: object) -> Fast | None:
    """The goal bank's fast pi table (step bit -> pred mask, (child, clique) ratios)."""
    return getattr(g, "fast", None) or getattr(g, "_fast", None)


def vectorisable(bank: PolicyBank, divergence: str) -> bool:
    """Whether :func:`agnostic_scores` applies: a multiple of TV, every goal a fast table."""
    d = DIVERGENCES.get(divergence)
    return (
        d is not None
        and d.tv_multiple is not None
        and all(_fast(g) is not None for g in bank.goals)
    )


@dataclass(frozen=True, slots=True)
class Rows:
    """Done-sets over the goals' steps, ascending as integers.

    ``cols`` are the vocabulary bits of every goal step, ascending; ``words[i]``
    holds row i's done-set over those columns, 64 columns a word. Because ``cols``
    is ascending, integer order of the done-sets is the order of the reversed words.
    """

    vocab_size: int
    cols: tuple[int, ...]
    words: np.ndarray  # (N, W) uint64

    @classmethod
    def of(cls, bank: PolicyBank, done_sets: list[int]) -> Rows:
        cols = _goal_cols(bank)
        where = {b: k for k, b in enumerate(cols)}
        words = np.zeros((len(done_sets), _nwords(len(cols))), np.uint64)
        for i, d in enumerate(done_sets):
            for b in iter_bits(d):
                k = where[b]
                words[i, k // _WORD] |= np.uint64(1 << (k % _WORD))
        return cls(len(bank.vocab), cols, _sorted_unique(words))

    def __len__(self) -> int:
        return len(self.words)

    def done_sets(self) -> list[int]:
        """The done-sets as the bank's ``int`` masks, ascending."""
        out = np.zeros((len(self), _nwords(self.vocab_size)), np.uint64)
        for k, b in enumerate(self.cols):
            out[:, b // _WORD] |= (
                (self.words[:, k // _WORD] >> np.uint64(k % _WORD)) & np.uint64(1)
            ) << np.uint64(b % _WORD)
        parts = [out[:, w].tolist() for w in range(out.shape[1])]
        return [
            sum(int(x) << (_WORD * w) for w, x in enumerate(row))
            for row in zip(*parts, strict=True)
        ]


def _nwords(n: int) -> int:
    return max(1, -(-n // _WORD))


def _goal_cols(bank: PolicyBank) -> tuple[int, ...]:
    m = 0
    for g in bank.goals:
        m |= g.mask
    return tuple(iter_bits(m))


def _sorted_unique(words: np.ndarray) -> np.ndarray:
    """Rows sorted as integers (the last word is the most significant), duplicates dropped."""
    if not len(words):
        return words
    order = np.lexsort(tuple(words[:, w] for w in range(words.shape[1])))
    words = words[order]
    keep = np.ones(len(words), bool)
    keep[1:] = (words[1:] != words[:-1]).any(axis=1)
    return words[keep]


def _local_ideals(g: object, fast: Fast, cap: int) -> np.ndarray | None:
    """Every done-set of goal g over its own bits (bit i = ``g.bits[i]``), or None past cap."""
    bits = g.bits  # type: ignore[attr-defined]
    local = {b: i for i, b in enumerate(bits)}
    preds = [sum(1 << local[p] for p in iter_bits(fast[b][0])) for b in bits]
    layer = np.zeros(1, np.int64)
    out = [layer]
    total = 1
    for _ in bits:
        nxt = [
            layer[((layer >> i) & 1 == 0) & (layer & pred == pred)] | (1 << i)
            for i, pred in enumerate(preds)
        ]
        layer = np.unique(np.concatenate(nxt))
        total += len(layer)
        if total > cap:
            return None
        out.append(layer)
    return np.concatenate(out)


def _python_ideals(g: object, cap: int) -> list[int] | None:
    """The same for any goal, through ``enabled`` (choices, blocks, > 62 steps)."""
    local = {0}
    frontier = [0]
    while frontier:
        d = frontier.pop()
        for b in g.enabled(d):  # type: ignore[attr-defined]
            nd = d | (1 << b)
            if nd not in local:
                local.add(nd)
                frontier.append(nd)
                if len(local) > cap:
                    return None
    return sorted(local)


def reachable_rows(bank: PolicyBank, limit: int) -> Rows | None:
    """The reachable done-sets (see :func:`reachable_done_sets`) as :class:`Rows`."""
    cols = _goal_cols(bank)
    where = {b: k for k, b in enumerate(cols)}
    nw = _nwords(len(cols))
    per_goal: list[np.ndarray] = []
    for g in bank.goals:
        fast = _fast(g)
        if fast is not None and len(g.bits) <= 62:
            ideals = _local_ideals(g, fast, limit)
            if ideals is None:
                return None
            w = np.zeros((len(ideals), nw), np.uint64)
            for i, b in enumerate(g.bits):
                k = where[b]
                w[:, k // _WORD] |= ((ideals >> i) & 1).astype(np.uint64) << np.uint64(k % _WORD)
        else:
            found = _python_ideals(g, limit)
            if found is None:
                return None
            w = Rows.of(bank, found).words
        per_goal.append(w)
    # past the limit when a goal's done-sets plus the union of the earlier goals' exceed it
    if sum(len(w) for w in per_goal) > limit:
        seen = np.zeros((0, nw), np.uint64)
        for w in per_goal:
            if len(w) + len(seen) > limit:
                return None
            seen = _sorted_unique(np.concatenate([seen, w]))
    return Rows(len(bank.vocab), cols, _sorted_unique(np.concatenate(per_goal)))


@dataclass(frozen=True, slots=True)
class _Plan:
    """The fast tables as index arrays: one row of values per distinct (step, masks) entry.

    Goals that share a step with the same predecessors and clique ratios (variants of
    one base) share that entry's row; ``columns`` lists, per goal step in vocabulary
    order and then the virtual "finished" step, the rows of its owning goals.
    """

    masks: np.ndarray  # (M, W) uint64: mask m over the goal columns, 64 a word
    sizes: np.ndarray  # (M,) popcounts, in the count dtype
    col: np.ndarray  # (U,) mask index of entry u's step alone
    pred: np.ndarray  # (U,) mask index of its predecessors
    child: np.ndarray  # (R,) mask index of each distinct (child, clique) ratio's child
    clique: np.ndarray  # (R,) and of its clique
    ratios: tuple[tuple[np.ndarray, np.ndarray], ...]  # per depth: entry rows, ratio index
    whole: np.ndarray  # (W,) mask index of each distinct goal mask (rows U..U+W-1)
    columns: tuple[np.ndarray, ...]


def _plan(bank: PolicyBank, cols: tuple[int, ...]) -> _Plan:
    where = {b: k for k, b in enumerate(cols)}
    index: dict[int, int] = {0: 0}

    def mask_id(m: int) -> int:
        return index.setdefault(m, len(index))

    entries: dict[tuple[int, int, tuple[tuple[int, int], ...]], int] = {}
    owners: list[list[tuple[int, int]]] = [[] for _ in cols]
    for g in bank.goals:
        fast = _fast(g)
        assert fast is not None
        for b in g.bits:
            p, ratios = fast[b]
            key = (where[b], mask_id(p), tuple((mask_id(c), mask_id(q)) for c, q in ratios))
            owners[where[b]].append((0, entries.setdefault(key, len(entries))))
    wholes: dict[int, int] = {}
    finished = [(1, wholes.setdefault(mask_id(g.mask), len(wholes))) for g in bank.goals]
    pairs: dict[tuple[int, int], int] = {}  # variants share their clique ratios
    depth: list[list[tuple[int, int]]] = []
    for (_, _, ratios), u in entries.items():
        for t, pair in enumerate(ratios):
            if len(depth) <= t:
                depth.append([])
            depth[t].append((u, pairs.setdefault(pair, len(pairs))))
    for b in cols:
        mask_id(1 << b)
    masks = np.zeros((len(index), _nwords(len(cols))), np.uint64)
    for m, j in index.items():
        for b in iter_bits(m):
            masks[j, where[b] // _WORD] |= np.uint64(1 << (where[b] % _WORD))
    n_u = len(entries)
    columns = tuple(
        np.array([u + n_u * w for w, u in o], np.intp) for o in (*owners, finished) if o
    )
    arr = [tuple(np.array(x, np.intp) for x in zip(*level, strict=True)) for level in depth]
    keys = list(entries)
    return _Plan(
        masks,
        np.bitwise_count(masks).sum(axis=1, dtype=_count_dtype(len(cols))),
        np.array([index[1 << cols[k[0]]] for k in keys], np.intp),
        np.array([k[1] for k in keys], np.intp),
        np.array([c for c, _ in pairs], np.intp),
        np.array([q for _, q in pairs], np.intp),
        tuple(arr),
        np.array(list(wholes), np.intp),
        columns,
    )  # type: ignore[arg-type]


def _count_dtype(columns: int) -> type[np.unsignedinteger]:
    """The smallest unsigned dtype that holds a count of up to ``columns`` steps."""
    return np.uint8 if columns < 1 << 8 else np.uint16 if columns < 1 << 16 else np.uint32


def _entry_values(plan: _Plan, words: np.ndarray) -> np.ndarray:
    """(U + W, B): pi_g(s | D) of every distinct entry, then "g finished", per done-set.

    ``words`` are the block's done-sets (:class:`Rows` words). ``rem[m]`` is
    ``|mask m - D|``, an exact small integer: ``pi`` divides two of them as float64.
    """
    rem = np.repeat(plan.sizes[:, None], len(words), axis=1)
    for w in range(words.shape[1]):
        rem -= np.bitwise_count(plan.masks[:, w, None] & words[None, :, w]).astype(rem.dtype)
    enabled = (rem[plan.col] != 0) & (rem[plan.pred] == 0)
    # each distinct ratio once; 0 only where its child is done
    remf = rem.astype(np.float64)
    ratio = remf[plan.child] / np.maximum(remf[plan.clique], 1.0)
    p = np.ones(enabled.shape)
    for ent, r in plan.ratios:  # p *= child / clique, outermost clique first
        p[ent] *= ratio[r]  # entries are distinct within a depth
    p *= enabled  # p >= 0, so this is p[~enabled] = 0 exactly
    finished = (rem[plan.whole] == 0).astype(np.float64)
    return np.concatenate([p, finished])


def _tv_of_block(plan: _Plan, values: np.ndarray, n: int) -> np.ndarray:
    """sum_{i<j} TV for each done-set, with the float operations of ``informativeness``.

    There, each column of the goals' matrix is sorted and the sorted columns are
    added rank by rank, first column to last; then ``C(n,2) - ranks . (n-1, ..., 0)``
    with the products added left to right (:func:`~cdp_symbolic.reductions.dot`, no
    BLAS, so the same bits on every CPU). A column's sorted values are zeros below its
    owners' sorted values, and adding an exact zero changes nothing, so each column
    (the steps in vocabulary order, then "finished") adds only its owners' sorted
    values into the top ranks.
    """
    ranks = np.zeros((values.shape[1], n))
    for ent in plan.columns:
        ranks[:, n - len(ent) :] += np.sort(values[ent].T, axis=1)
    mins = row_dots(ranks, np.arange(n - 1, -1, -1, dtype=float))
    return np.maximum(0.0, n * (n - 1) / 2 - mins)


def agnostic_scores(
    bank: PolicyBank,
    rows: Rows,
    divergence: str,
    progress: Callable[[int, int], None] | None = None,
) -> np.ndarray:
    """M(s, {}) with every goal taking part, for every row (needs :func:`vectorisable`)."""
    plan = _plan(bank, rows.cols)
    n = len(bank.goals)
    out = np.empty(len(rows))
    for start in range(0, len(rows), _BLOCK):
        block = slice(start, min(start + _BLOCK, len(rows)))
        if n < 2:
            out[block] = 0.0
            continue
        out[block] = _tv_of_block(plan, _entry_values(plan, rows.words[block]), n)
        if progress is not None:
            progress(block.stop, len(rows))
    times = DIVERGENCES[divergence].tv_multiple
    return out if times == 1.0 else times * out


def reachable_done_sets(bank: PolicyBank, limit: int) -> set[int] | None:
    """All done-sets reachable by a human following one goal, or None past ``limit``.

    "Past the limit": some goal's own done-sets plus those of the goals before it
    number more than ``limit``.
    """
    rows = reachable_rows(bank, limit)
    return None if rows is None else set(rows.done_sets())


def sampled_done_sets(bank: PolicyBank, rng: np.random.Generator, samples: int) -> set[int]:
    out: set[int] = {0}
    for g in bank.goals:
        for _ in range(samples):
            d = 0
            for b in sample_sequence(g, rng):
                d |= 1 << b
                out.add(d)
    return out


def precompute(
    bank: PolicyBank,
    divergence: str,
    theta: float | None,
    limit: int,
    rng: np.random.Generator,
    samples: int,
    progress: Callable[[int, int], None] | None = None,
) -> CdpTable:
    """Score M(s, {}) (every goal takes part) over the reachable or sampled done-sets.

    ``theta=None`` picks the 95th percentile of the scores: the top 5 % of states are
    the CDPs (the history-agnostic M is high almost everywhere once goals are many).
    When ties at the maximum leave nothing above it, theta drops to the next value.
    """
    rows = reachable_rows(bank, limit)
    exact = rows is not None
    if rows is None:
        rows = Rows.of(bank, sorted(sampled_done_sets(bank, rng, samples)))
    ordered = rows.done_sets()
    if vectorisable(bank, divergence):
        vals = agnostic_scores(bank, rows, divergence, progress)
        scores = dict(zip(ordered, vals.tolist(), strict=True))
    else:
        scores = {}
        for k, d in enumerate(ordered):
            scores[d] = score(bank, d, None, divergence, History.AGNOSTIC)
            if progress is not None and (k % 500 == 0 or k == len(ordered) - 1):
                progress(k + 1, len(ordered))
    if theta is None:
        vals = np.fromiter(scores.values(), float, len(scores))
        theta = float(np.quantile(vals, QUANTILE, method="lower"))
        below = vals[vals < vals.max()]
        if not (vals > theta).any() and below.size:  # ties at the top: keep the maxima
            theta = float(below.max())
    return CdpTable(divergence, theta, exact, scores, 0 if exact else samples)
