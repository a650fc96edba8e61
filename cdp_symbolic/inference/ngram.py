"""The paper's n-gram next-step model (Sec. 4.3.1), fitted on sampled sequences.

``P(next | last n steps)`` by counting. Unseen contexts back off to shorter ones
(n-1, ..., 1); when even that fails, or when the caller asks for the paper's
behaviour, a fallback distribution is used (the paper: the belief's most likely
goals). Steps already done are never proposed.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

Dist = dict[str, float]
BOS = "<s>"


@dataclass
class NGramModel:
    """Counts of what follows each context of up to ``n`` previous steps."""

    n: int = 3
    backoff: bool = True
    counts: dict[tuple[str, ...], Counter[str]] = field(
        default_factory=lambda: defaultdict(Counter)
    )

    def fit(self, sequences: Iterable[Sequence[str]]) -> NGramModel:
        """Count every (context of k <= n previous steps, next step) pair.

        Sequences are padded with ``<s>`` at the start, so a context shorter than the
        history is anchored: with ``n`` at least the history length it is the whole
        prefix, and the model converges to the exact next-step mixture.
        """
        for seq in sequences:
            padded = [BOS] * self.n + list(seq)
            for t, step in enumerate(seq, start=self.n):
                for k in range(self.n + 1) if self.backoff else (self.n,):
                    self.counts[tuple(padded[t - k : t])][step] += 1
        return self

    def next_steps(
        self,
        history: Sequence[str],
        exclude: Iterable[str] = (),
        fallback: Callable[[], Dist] | None = None,
    ) -> tuple[Dist, int]:
        """(distribution, context length used); length -1 means the fallback answered."""
        banned = set(exclude) | set(history)
        padded = [BOS] * self.n + list(history)
        for k in range(self.n, -1, -1) if self.backoff else (self.n,):
            c = self.counts.get(tuple(padded[len(padded) - k :]) if k else ())
            kept = {s: v for s, v in (c or {}).items() if s not in banned}
            total = sum(kept.values())
            if total:
                return {s: v / total for s, v in sorted(kept.items())}, k
        if fallback is not None:
            return fallback(), -1
        return {}, -1

    def top(
        self,
        history: Sequence[str],
        b: int,
        exclude: Iterable[str] = (),
        fallback: Callable[[], Dist] | None = None,
    ) -> list[str]:
        """The ``b`` most likely next steps (ties broken by name)."""
        dist, _ = self.next_steps(history, exclude, fallback)
        return [s for s, _ in sorted(dist.items(), key=lambda t: (-t[1], t[0]))[:b]]

    def to_json(self) -> dict:
        return {
            "n": self.n,
            "backoff": self.backoff,
            "counts": [
                [list(ctx), dict(sorted(c.items()))] for ctx, c in sorted(self.counts.items())
            ],
        }

    @classmethod
    def from_json(cls, data: dict) -> NGramModel:
        m = cls(n=int(data["n"]), backoff=bool(data["backoff"]))
        for ctx, c in data["counts"]:
            m.counts[tuple(ctx)] = Counter(c)
        return m
