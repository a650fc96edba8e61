"""How hard goals are to tell apart for a passive observer, exactly (SPEC §11).

The human acts alone and follows a uniformly drawn linearization of its goal g; the
observer keeps ``L``, the goals with which the prefix so far is consistent.

- ``wcd(g1, g2)``: the longest sequence that is a prefix of a linearization of both
  (worst-case distinctiveness, Keren, Gal and Karpas 2014); the diagonal holds |g|.
- ``T_id``: the first t at which ``L = {g}``, else |g| (the goal is done first).
- Revealing steps: the step at which ``L`` becomes ``{g}``, with the probability of
  being that step under g.

All of it comes from one forward pass over the states ``(D, L)`` with ``|L| >= 2``.
``L`` is not a function of the done-set ``D`` (``(a b)`` and ``(b a)`` share D, yet a
chain ``a -> b`` accepts only one of them), but its update is: for ``g' in L``, D is a
valid prefix-set of g', so ``enabled_g'(D)`` is a function of D, and
``L' = {g' in L : s in enabled_g'(D)}``. The pass keeps ``N(D, L)``, the number of
step orders that reach ``(D, L)``; this number is the same whichever goal of L is the
true one. A prefix p valid for g has probability ``C_g(D_p) / |P_g|`` under g
(the product of ``pi_g`` telescopes), so every quantity is an exact integer sum divided
by ``|P_g|``: no fractions inside the loop.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from math import comb, perm

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.grounding.task import iter_bits
from cdp_symbolic.htn.model import NodeKind
from cdp_symbolic.policies.bank import GoalBank, PolicyBank
from cdp_symbolic.policies.compiled import CNode, count_poly

#: Default bound on the (D, L) states of the exact pass (about 0.5 GB, under a minute).
MAX_STATES = 2_000_000

Progress = Callable[[str, int, int], None]
State = tuple[int, int]  # (done-set D, consistent goals L), both bitmasks


@dataclass(frozen=True, slots=True)
class GoalIdentification:
    """The passive identification of one goal, exact.

    ``expected_length`` is E|g| (|g| itself unless the goal has choices),
    ``ratio`` = E[T_id] / E|g|.
    """

    name: str
    expected_length: Fraction
    expected_id_steps: Fraction
    p_identified_before_end: Fraction
    revealing: dict[str, Fraction]

    @property
    def ratio(self) -> Fraction:
        return (
            self.expected_id_steps / self.expected_length if self.expected_length else Fraction(0)
        )


@dataclass(frozen=True, slots=True)
class Distinctiveness:
    """wcd per pair with a witness, and every goal's identification (see the module)."""

    goals: tuple[str, ...]
    wcd: tuple[tuple[int, ...], ...]
    witness: dict[tuple[int, int], tuple[str, ...]]
    identification: tuple[GoalIdentification, ...]
    states: int
    state_bound: int

    @property
    def wcd_max(self) -> int:
        """The domain's wcd: the largest off-diagonal entry (0 for a single goal)."""
        return wcd_max(self.wcd)

    def most_ambiguous(self, k: int = 3) -> list[tuple[int, int]]:
        """The k pairs (i < j) with the largest wcd; ties by goal order."""
        return most_ambiguous(self.wcd, k)


def wcd_max(wcd: Sequence[Sequence[int]]) -> int:
    """The largest off-diagonal entry of a wcd matrix (0 for a single goal)."""
    n = len(wcd)
    return max((wcd[i][j] for i in range(n) for j in range(i + 1, n)), default=0)


def most_ambiguous(wcd: Sequence[Sequence[int]], k: int = 3) -> list[tuple[int, int]]:
    """The k pairs (i < j) of a wcd matrix with the largest entry; ties by goal order."""
    n = len(wcd)
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    return sorted(pairs, key=lambda p: (-wcd[p[0]][p[1]], p))[:k]


def done_sets(n: CNode, allowed: int) -> tuple[int, int]:
    """(incomplete, complete) valid done-sets of ``n`` that use only ``allowed`` steps.

    A valid done-set is the set of steps of some prefix of a linearization: a downset
    of the order; for a choice, of one alternative; for a non-interleaving clique, with
    at most one block started and unfinished. "Complete" done-sets finish ``n``.
    """
    if n.kind is NodeKind.STEP:
        return (1, 1) if n.mask & allowed else (1, 0)
    kids = [done_sets(c, allowed) for c in n.children]
    if n.kind is NodeKind.CHAIN:
        inc, mult = 0, 1
        for k_inc, k_comp in kids:
            inc += mult * k_inc
            mult *= k_comp
            if not mult:
                break
        return inc, mult
    if n.kind is NodeKind.CHOICE:  # the empty set, or a non-empty one of one alternative
        return 1 + sum(k_inc - 1 for k_inc, _ in kids), sum(k_comp for _, k_comp in kids)
    comp = 1
    for _, k_comp in kids:
        comp *= k_comp
    if n.interleave:
        total = 1
        for k_inc, k_comp in kids:
            total *= k_inc + k_comp
        return total - comp, comp
    closed = 1  # every block empty or complete
    for _, k_comp in kids:
        closed *= 1 + k_comp
    total = closed + sum((k_inc - 1) * closed // (1 + k_comp) for k_inc, k_comp in kids)
    return total - comp, comp


def estimate_states(bank: PolicyBank, goals: Sequence[int]) -> int:
    """An upper bound on the done-sets the exact pass can visit, without visiting them.

    Every such D is a valid done-set of two goals at once, so of each goal restricted
    to the steps it shares with another selected goal; the bound sums those counts.
    (The pass visits (D, L) pairs, usually a few per D.)
    """
    masks = [bank.goals[i].mask for i in goals]
    total = 0
    for a, i in enumerate(goals):
        shared = 0
        for b, m in enumerate(masks):
            if b != a:
                shared |= masks[a] & m
        total += sum(done_sets(bank.goals[i].root, shared)) if len(goals) > 1 else 1
    return total


class _Counter:
    """C_g(D) for one goal: a product of multinomials over its cliques when the goal
    has no choice and no non-interleaving clique (``GoalBank.count`` otherwise)."""

    __slots__ = ("goal", "cliques", "cache")

    def __init__(self, goal: GoalBank) -> None:
        self.goal = goal
        self.cliques: list[tuple[int, tuple[int, ...]]] | None = []
        self.cache: dict[int, int] = {}
        stack = [goal.root]
        while stack:
            n = stack.pop()
            if n.kind is NodeKind.CHOICE or (n.kind is NodeKind.CLIQUE and not n.interleave):
                self.cliques = None
                break
            if n.kind is NodeKind.CLIQUE:
                singles = 0
                for c in n.children:
                    if c.kind is NodeKind.STEP:
                        singles |= c.mask
                self.cliques.append(
                    (singles, tuple(c.mask for c in n.children if c.kind is not NodeKind.STEP))
                )
            stack.extend(n.children)

    def __call__(self, done: int) -> int:
        if self.cliques is None:
            return self.goal.count(done)
        got = self.cache.get(done)
        if got is None:
            rem = ~done
            got = 1
            for singles, kids in self.cliques:  # (sum r)! / prod r!; a single step has r <= 1
                total = 0
                for m in kids:
                    r = (m & rem).bit_count()
                    total += r
                    got *= comb(total, r)
                left = (singles & rem).bit_count()
                got *= perm(total + left, left)
            self.cache[done] = got
        return got


def expected_length(g: GoalBank) -> Fraction:
    lengths = count_poly(g.root, 0)
    return Fraction(sum(ln * c for ln, c in lengths.items()), sum(lengths.values()))


def distinctiveness(
    bank: PolicyBank,
    goals: Sequence[int] | None = None,
    max_states: int = MAX_STATES,
    progress: Progress | None = None,
) -> Distinctiveness:
    """wcd, witnesses, E[T_id], P(T_id < |g|) and revealing steps over ``goals``.

    ``goals`` are indices into ``bank`` (default: all); the observer's candidates are
    those goals only. Raises :class:`StateLimitError` (a :class:`CdpInputError`) as soon
    as the pass creates more than ``max_states`` (D, L) states.
    """
    idx = tuple(range(len(bank))) if goals is None else tuple(goals)
    k = len(idx)
    gb = [bank.goals[i] for i in idx]
    steps = bank.vocab.steps
    lengths = [g.max_length for g in gb]
    wcd = [[lengths[a] if a == b else 0 for b in range(k)] for a in range(k)]
    first_at: dict[tuple[int, int], State] = {}  # pair -> the state its witness reaches
    tally = _Tally(gb)
    bound = estimate_states(bank, idx)
    if k == 1:  # the only candidate is known before the first step
        tally.before[0] = gb[0].num_policies if lengths[0] else 0
    level: dict[State, int] = {(0, (1 << k) - 1): 1} if k > 1 else {}
    parents: list[dict[State, tuple[State, int]]] = []
    visited, t, horizon = len(level), 0, max(lengths, default=0)
    while level:
        if progress is not None:
            progress("distinctiveness", t, horizon)
        _record_pairs(level, t, wcd, first_at)
        try:
            level, back = tally.expand(level, t, max_states - visited)
        except _Overflow:
            raise StateLimitError(
                f"the exact distinctiveness pass passes {max_states:,} (D, L) states at step "
                f"{t + 1} of at most {horizon} (upper bound {bound:,} done-sets)",
                param="max_states",
                hint="raise --max-states or narrow --goals",
            ) from None
        visited += len(level)
        parents.append(back)
        t += 1
    if progress is not None:
        progress("distinctiveness", horizon, horizon)
    witness = {pair: _path(parents, first_at[pair], steps) for pair in first_at}
    return Distinctiveness(
        tuple(g.name for g in gb),
        tuple(tuple(r) for r in wcd),
        witness,
        tally.result(steps),
        visited,
        bound,
    )


class StateLimitError(CdpInputError):
    """The exact pass would pass ``max_states`` (D, L) states (``cdp diagnose`` then
    falls back to :mod:`cdp_symbolic.inference.distinct_mc`)."""


class _Overflow(Exception):
    """The next level would pass the state budget."""


class _Tally:
    """One level of the pass, and the exact integer numerators (over |P_g|) it adds up:
    ``t * mass`` for E[T_id], the mass identified before the last step, and the mass
    of each revealing step."""

    def __init__(self, gb: Sequence[GoalBank]) -> None:
        self.gb = gb
        self.counts = [_Counter(g) for g in gb]
        self.e_num = [0] * len(gb)
        self.before = [0] * len(gb)
        self.reveal: list[dict[int, int]] = [{} for _ in gb]
        # per done-set D of the current level: {goal alive at D: enabled_g(D) as a mask}
        self.enabled = {0: {a: g.enabled_mask(0) for a, g in enumerate(gb)}}

    def expand(
        self, level: dict[State, int], t: int, room: int
    ) -> tuple[dict[State, int], dict[State, tuple[State, int]]]:
        """The states of level t + 1 with their order counts, and each one's first parent
        (and ``self.enabled`` for level t + 1, step by step from level t's)."""
        gb, counts, enabled, ahead = self.gb, self.counts, self.enabled, {}
        e_num, before, reveal = self.e_num, self.before, self.reveal
        nxt: dict[State, int] = {}
        back: dict[State, tuple[State, int]] = {}
        for state, n in level.items():
            done, alive = state
            by_step, complete = _step_table(gb, done, alive, enabled[done])
            for a in iter_bits(alive & complete):  # g is done while others still agree
                e_num[a] += t * n
            for s, nl in by_step:
                d2 = done | (1 << s)
                if nl & (nl - 1):  # still two goals or more
                    key = (d2, nl)
                    if key in nxt:
                        nxt[key] += n
                        continue
                    if len(nxt) >= room:
                        raise _Overflow
                    nxt[key] = n
                    back[key] = (state, s)
                    en, en2 = enabled[done], ahead.setdefault(d2, {})
                    for a in iter_bits(nl):
                        if a not in en2:
                            en2[a] = gb[a].enabled_after(en[a], done, s)
                    continue
                a = nl.bit_length() - 1  # identified by s: absorb, under g_a's policy
                mass = n * counts[a](d2)
                e_num[a] += (t + 1) * mass
                reveal[a][s] = reveal[a].get(s, 0) + mass
                if not gb[a].is_complete(d2):
                    before[a] += mass
        self.enabled = ahead
        return nxt, back

    def result(self, steps: Sequence[str]) -> tuple[GoalIdentification, ...]:
        out = []
        for a, g in enumerate(self.gb):
            total = g.num_policies
            masses = sorted(self.reveal[a].items(), key=lambda x: (-x[1], x[0]))
            out.append(
                GoalIdentification(
                    name=g.name,
                    expected_length=expected_length(g),
                    expected_id_steps=Fraction(self.e_num[a], total),
                    p_identified_before_end=Fraction(self.before[a], total),
                    revealing={steps[s]: Fraction(m, total) for s, m in masses},
                )
            )
        return tuple(out)


def _step_table(
    gb: Sequence[GoalBank], done: int, alive: int, enabled: dict[int, int]
) -> tuple[list[tuple[int, int]], int]:
    """([(step, goals of ``alive`` enabling it at D)] by step, goals of ``alive`` complete
    at D) from {goal: enabled_g(D)}, via groups of steps with the same goals (few)."""
    groups: list[tuple[int, int]] = []  # (goals, the steps exactly they enable)
    complete = 0
    for a in iter_bits(alive):
        en, goal = enabled[a], 1 << a
        if not en:
            complete |= goal if gb[a].is_complete(done) else 0
            continue
        split = []
        for owners, steps in groups:
            both = steps & en
            if both:
                en ^= both
                split.append((owners | goal, both))
                if both != steps:
                    split.append((owners, steps ^ both))
            else:
                split.append((owners, steps))
        if en:
            split.append((goal, en))
        groups = split
    by_step = []
    for owners, steps in groups:
        while steps:
            low = steps & -steps
            steps ^= low
            by_step.append((low.bit_length() - 1, owners))
    by_step.sort()
    return by_step, complete


def _record_pairs(
    level: dict[State, int], t: int, wcd: list[list[int]], first_at: dict[tuple[int, int], State]
) -> None:
    """Every pair that agrees on some prefix of length t has wcd >= t."""
    seen: set[int] = set()
    for state in level:
        alive = state[1]
        if alive in seen:
            continue
        seen.add(alive)
        members = list(iter_bits(alive))
        for x, a in enumerate(members):
            row = wcd[a]
            for b in members[x + 1 :]:
                if row[b] < t or (a, b) not in first_at:
                    row[b] = wcd[b][a] = t
                    first_at[(a, b)] = state


def _path(
    parents: list[dict[State, tuple[State, int]]], state: State, steps: Sequence[str]
) -> tuple[str, ...]:
    """The first-found step order that reaches ``state`` (lexicographically least)."""
    out: list[str] = []
    t = state[0].bit_count()
    while t > 0:
        state, s = parents[t - 1][state]
        out.append(steps[s])
        t -= 1
    return tuple(reversed(out))
