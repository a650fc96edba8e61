"""The toolkit's exact recogniser on goal-recognition benchmark files (``cdp gr-score``).

The generative model is the exporter's own: the goal g is uniform over the hypotheses,
the human's linearization l is uniform over P_g (SPEC's pi_g, the Bayes filter's
human), and at p % observed the k = ceil(p/100 |l|) observations are a uniform k-subset
of l's positions, kept in order. The exact posterior given the observed sequence o is

    P(g | o) ∝ (1/|P_g|) * sum over l in P_g with o a subsequence of l and
               ceil(p/100 |l|) = |o| of 1 / C(|l|, |o|).

With 100 % observed this is the Bayes filter's posterior after the whole sequence.
The sum is counted exactly, by length: a goal's steps are distinct, so o is a
subsequence of l exactly when every o_i is a step of g and l does o_i only after
o_{i-1}; the count of such l of each length is a memoised sum over the reachable
done-sets (``count_containing``). When p is not known (an archive outside a
``<pct>/`` folder) the 1/C(|l|, |o|) factor and the length condition are still used
with every length allowed. Past ``max_states`` done-sets for one (goal, observation)
pair the count is estimated from ``MC_SAMPLES`` uniform samples instead (the row's
``method`` then says so).

Noisy archives (K inserted observations, K from ``export.json``) are scored with K of
the observations taken as noise, every K-subset equally likely and the noise's own
likelihood the same under every goal: P(o | g) ∝ sum over K-subsets S of P(o \\ S | g).
That last part is an approximation (the exporter draws a noise action from those
applicable in the plan's state, which depends on the goal); the rest is exact.
Observations that no goal explains leave every weight 0, and the belief is then uniform
over the hypotheses (``explained`` false).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from itertools import combinations
from math import comb
from typing import Any

import numpy as np

from cdp_symbolic.errors import CdpInputError

MAX_STATES = 2_000_000
"""Done-sets the exact count may visit for one (goal, observation) pair."""

MC_SAMPLES = 20_000

MAX_NOISE_SUBSETS = 100_000
"""K-subsets of one problem's observations the noise model may sum over."""


class _TooMany(Exception):
    pass


def count_containing(bank: Any, obs: list[int], max_states: int = MAX_STATES) -> dict[int, int]:
    """Length -> number of linearizations of ``bank``'s goal of that length that contain
    the step bits ``obs`` as a subsequence (lengths with none are left out)."""
    if len(set(obs)) != len(obs) or any(b < 0 or not (bank.mask >> b) & 1 for b in obs):
        return {}
    # each observed step waits on the one observed before it (-1: the first, or unobserved)
    prev = {b: (obs[i - 1] if i else -1) for i, b in enumerate(obs)}
    need = sum(1 << b for b in obs)
    memo: dict[int, dict[int, int]] = {}

    def f(done: int) -> dict[int, int]:
        got = memo.get(done)
        if got is not None:
            return got
        if bank.is_complete(done):  # a choice may have skipped an observed step
            return {done.bit_count(): 1} if done & need == need else {}
        if len(memo) >= max_states:
            raise _TooMany
        total: dict[int, int] = {}
        for b in bank.enabled(done):
            p = prev.get(b, -1)
            if p < 0 or (done >> p) & 1:
                for n, c in f(done | (1 << b)).items():
                    total[n] = total.get(n, 0) + c
        memo[done] = total
        return total

    import sys

    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, 4 * len(bank.bits) + 1000))
    try:
        return {n: c for n, c in sorted(f(0).items()) if c}
    finally:
        sys.setrecursionlimit(old)


def likelihood(by_length: dict[int, int], k: int, pct: int | None, total: int) -> Fraction:
    """P(o | g) from the counts by length: uniform l, a uniform k-subset of its positions."""
    from math import ceil, comb

    out = Fraction(0)
    for n, c in by_length.items():
        if pct is not None and ceil(pct * n / 100) != k:
            continue
        out += Fraction(c, comb(n, k))
    return out / total


def contains(seq: list[int], obs: list[int]) -> bool:
    it = iter(seq)
    return all(any(x == o for x in it) for o in obs)


@dataclass(frozen=True, slots=True)
class Belief:
    probs: tuple[Fraction, ...]  # per hypothesis, exact (or the estimate's fraction)
    method: str  # "exact" or "monte-carlo"
    explained: bool


def belief(
    bank: Any,
    goals: list[int],
    obs: list[int],
    pct: int | None = None,
    max_states: int = MAX_STATES,
    rng: np.random.Generator | None = None,
    noise: int = 0,
) -> Belief:
    """P(g | o) over ``goals`` (indices into the policy bank) for observed step bits
    (-1: an observation that is no step) at ``pct`` % observed (None: not known).

    ``noise`` K > 0: K of the observations are noise, every K-subset equally likely and
    the noise's likelihood taken as the same under every goal (the exporter draws it
    from the actions applicable in the plan's state, which this does not model), so
    P(o | g) ∝ sum over K-subsets S of P(o without S | g)."""
    method = "exact"
    k = min(noise, len(obs))
    if comb(len(obs), k) > MAX_NOISE_SUBSETS:
        raise CdpInputError(
            f"expected at most {MAX_NOISE_SUBSETS:,} ways to pick the {k} noise observations, "
            f"found {comb(len(obs), k):,} ({len(obs)} observations)",
            param="noise",
        )
    weights: list[Fraction] = []
    for g in goals:
        gb = bank.goals[g]
        w = Fraction(0)
        for drop in combinations(range(len(obs)), k):
            kept = [b for i, b in enumerate(obs) if i not in drop]
            if any(b < 0 or not (gb.mask >> b) & 1 for b in kept):
                continue
            try:
                by_length = count_containing(gb, kept, max_states)
                total = gb.num_policies
            except _TooMany:
                from cdp_symbolic.policies.sampling import sample_sequence

                method = "monte-carlo"
                r = rng or np.random.default_rng(0)
                by_length = {}
                for _ in range(MC_SAMPLES):
                    seq = sample_sequence(gb, r)
                    if contains(seq, kept):
                        by_length[len(seq)] = by_length.get(len(seq), 0) + 1
                total = MC_SAMPLES
            w += likelihood(by_length, len(kept), pct, total)
        weights.append(w)
    z = sum(weights)
    if z == 0:
        return Belief(tuple(Fraction(1, len(goals)) for _ in goals), method, False)
    return Belief(tuple(w / z for w in weights), method, True)


def parse_obs(task: Any, text: str, path: str) -> list[int | None]:
    """obs.dat's ground actions as action indices (None: not an action of the domain)."""
    out: list[int | None] = []
    for line in text.splitlines():
        s = " ".join(line.strip().lower().replace("(", " ( ").replace(")", " ) ").split())
        if not s:
            continue
        s = s.replace("( ", "(").replace(" )", ")")
        out.append(task.action_index(s))
    return out


def score(
    folder: Any,
    dom: Any,
    hypotheses: dict[str, str],
    max_states: int = MAX_STATES,
    noise: int = 0,
) -> dict[str, Any]:
    """Top-1 and in-set accuracy by (noisy?, observed %) over every archive in ``folder``;
    the archives under a ``-noisy`` folder are scored with ``noise`` K (``belief``)."""
    from pathlib import Path

    from cdp_symbolic.export.gr import read_tar

    folder = Path(folder)
    bank, task = dom.bank, dom.task
    archives = sorted(p for p in folder.rglob("*.tar.bz2"))
    if not archives:
        raise CdpInputError(
            "expected .tar.bz2 problems under the folder, found none", path=str(folder)
        )
    rows: dict[tuple[bool, int | None], list[dict[str, Any]]] = {}
    methods: set[str] = set()
    for arc in archives:
        files = read_tar(arc.read_bytes(), str(arc))
        for need in ("hyps.dat", "obs.dat", "real_hyp.dat"):
            if need not in files:
                raise CdpInputError(
                    f"expected {need} in the archive, found {sorted(files)}", path=str(arc)
                )
        hyps = [h.strip() for h in files["hyps.dat"].splitlines() if h.strip()]
        real = files["real_hyp.dat"].strip()
        if real not in hyps:
            raise CdpInputError("real_hyp.dat is not one of hyps.dat's lines", path=str(arc))
        goals = []
        for i, h in enumerate(hyps):
            if h not in hypotheses:
                raise CdpInputError(
                    f"hyps.dat line {i + 1} is no goal of {dom.name}: {h}", path=str(arc)
                )
            goals.append(bank.index(hypotheses[h]))
        pct = int(arc.parent.name) if arc.parent.name.isdigit() else None
        noisy = arc.parent.parent.name.endswith("-noisy")
        acts = parse_obs(task, files["obs.dat"], str(arc))
        # -1: an observation that is no ground action of the domain (only noise explains it)
        bits = [-1 if a is None else bank.vocab.index.get(task.actions[a].step, -1) for a in acts]
        try:
            b = belief(bank, goals, bits, pct, max_states, noise=noise if noisy else 0)
        except CdpInputError as err:
            from dataclasses import replace

            raise replace(err, path=str(arc), param=None) from None
        methods.add(b.method)
        best = max(b.probs)
        top = [i for i, p in enumerate(b.probs) if p == best]
        ri = hyps.index(real)
        rows.setdefault((noisy, pct), []).append(
            {
                "top1": Fraction(1, len(top)) if ri in top else Fraction(0),
                "in_set": ri in top,
                "spread": len(top),
                "explained": b.explained,
                "p_real": b.probs[ri],
            }
        )
    table = []
    for (noisy, pct), rs in sorted(rows.items(), key=lambda kv: (kv[0][0], kv[0][1] or 0)):
        n = len(rs)
        table.append(
            {
                "observed": pct,
                "noisy": noisy,
                "problems": n,
                "top1": round(float(sum(r["top1"] for r in rs) / n), 6),
                "in_set": round(sum(r["in_set"] for r in rs) / n, 6),
                "spread": round(sum(r["spread"] for r in rs) / n, 6),
                "p_real": round(float(sum(r["p_real"] for r in rs) / n), 6),
                "unexplained": sum(not r["explained"] for r in rs),
            }
        )
    return {
        "domain": dom.name,
        "archives": len(archives),
        "method": "exact" if methods == {"exact"} else "exact+monte-carlo",
        "max_states": max_states,
        "noise_model": (
            f"{noise} of each noisy problem's observations are noise, every {noise}-subset "
            "equally likely, the noise's own likelihood the same under every goal"
            if noise
            else "none"
        ),
        "rows": table,
    }
