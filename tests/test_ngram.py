"""The n-gram next-step model against the exact next-step distribution."""

from __future__ import annotations

import numpy as np

from cdp_symbolic.htn.model import Goal, GoalSet, chain, clique
from cdp_symbolic.inference.ngram import NGramModel
from cdp_symbolic.policies import build_bank
from cdp_symbolic.policies.sampling import sample_steps


def test_ngram_converges_to_the_exact_mixture() -> None:
    goals = GoalSet(
        (
            Goal("a", chain(clique("(x)", "(y)", "(z)"), "(w)")),
            Goal("b", clique("(x)", chain("(v)", "(w)"))),
        )
    )
    bank = build_bank(goals)
    rng = np.random.default_rng(1)
    seqs = [s for g in bank.goals for s in sample_steps(g, rng, 20000)]
    model = NGramModel(n=3).fit(seqs)
    # after (x): goal a (posterior 1/3 * 1/3 ... computed exactly below) vs b
    prefix = ["(x)"]
    done = bank.vocab.mask(prefix)
    lik = np.array([g.pi(bank.vocab.index["(x)"], 0) for g in bank.goals])
    post = lik / lik.sum()
    exact: dict[str, float] = {}
    for w, g in zip(post, bank.goals, strict=True):
        for bit, p in g.distribution(done).items():
            exact[bank.vocab.steps[bit]] = exact.get(bank.vocab.steps[bit], 0.0) + w * p
    got, k = model.next_steps(prefix)
    assert k == 3  # the whole (padded) prefix was seen
    assert set(got) == set(exact)
    for s, p in exact.items():
        assert abs(got[s] - p) < 0.02


def test_fallback_and_backoff() -> None:
    m = NGramModel(n=2).fit([["a", "b", "c"], ["a", "c", "b"]])
    assert m.next_steps(["a"])[0] == {"b": 0.5, "c": 0.5}
    assert m.next_steps(["x", "a"]) == ({"b": 0.5, "c": 0.5}, 1)  # backs off to ("a",)
    strict = NGramModel(n=2, backoff=False).fit([["a", "b", "c"]])
    dist, k = strict.next_steps(["q", "r"], fallback=lambda: {"z": 1.0})
    assert dist == {"z": 1.0} and k == -1
    assert NGramModel.from_json(m.to_json()).counts == m.counts
    assert m.top(["a"], 1) == ["b"]
