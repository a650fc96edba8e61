"""The receding-horizon planner, the methods registry and the collaborative runner."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from cdp_symbolic.baselines.registry import METHODS
from cdp_symbolic.evaluation.runner import plan_jobs, run_jobs
from cdp_symbolic.inference.tracker import Tracker
from cdp_symbolic.planning import CdpCost, Expander, Root, TreeConfig, search
from cdp_symbolic.planning.costs import cosine, future_belief, generality
from cdp_symbolic.scenarios.collab import Context, human_step, run_episode

NAMES = {
    "cdp",
    "cdp-general",
    "vanilla-cdp",
    "igm-best-leaf",
    "igm-original",
    "recursive-bayes",
    "bd-original",
    "passive",
    "oracle",
    "generality-only",
    "similarity-only",
    "expect-entropy",
    "expect-cdp",
}  # the last two: issue 16's expectimax planners


def test_registry_has_exactly_the_methods() -> None:
    assert set(METHODS) == NAMES


def test_old_names_are_aliases_with_a_notice() -> None:
    from cdp_symbolic.baselines.registry import ALIASES, get, resolve

    assert ALIASES == {"igm": "igm-best-leaf", "bayesian-delegation": "recursive-bayes"}
    for old, new in ALIASES.items():
        assert get(old) is METHODS[new]
        name, notice = resolve(old)
        assert name == new and notice is not None and "\n" not in notice
    assert resolve("cdp") == ("cdp", None)


@pytest.mark.parametrize("name", sorted(NAMES))
def test_every_method_finishes_every_furniture_goal(furniture, name) -> None:
    m = METHODS[name]
    for gi in range(len(furniture.bank)):
        ctx = Context(
            Tracker(furniture.task, furniture.bank),
            Expander(furniture.task, furniture.bank, m.tree),
            gi,
        )
        ep = run_episode(ctx, m.build(furniture.bank), gi, np.random.default_rng(gi), name)
        g = furniture.bank.goals[gi]
        assert g.is_complete(ctx.tracker.done)
        assert ep.steps_taken >= ep.goal_steps == g.realized_length(ctx.tracker.done)
        if name == "oracle":
            assert ep.steps_taken - ep.goal_steps <= 0


def _root(dom, turns):
    tr = Tracker(dom.task, dom.bank)
    for agent, step in turns:
        tr.apply(agent, step)
    return tr


def test_search_is_deterministic_and_full_width_dominates(kitchen) -> None:
    tr = _root(kitchen, [("human", "(gather yogurt)")])
    root = Root(tr.state, tr.done, tr.belief)
    cfg = TreeConfig(depth=2, robot_top=5, human_top=3)
    a = search(Expander(kitchen.task, kitchen.bank, cfg), root, CdpCost())
    b = search(Expander(kitchen.task, kitchen.bank, cfg), root, CdpCost())
    assert a == b and a.move is not None
    full = search(
        Expander(kitchen.task, kitchen.bank, replace(cfg, robot_top=None)), root, CdpCost()
    )
    assert full.leaves > a.leaves
    assert full.cost <= a.cost + 1e-12  # a superset of leaves cannot do worse


def test_leaf_terms_match_their_definitions(kitchen) -> None:
    """G(F) and bel(F) against a direct product of pi over the future's steps."""
    tr = _root(kitchen, [("human", "(gather oats)")])
    ex = Expander(kitchen.task, kitchen.bank, TreeConfig(depth=2))
    root = Root(tr.state, tr.done, tr.belief)
    start = _start(root, len(kitchen.bank))
    r = ex.robot_moves(start)[0]
    n1 = ex.child(start, r)
    h = ex.human_moves(n1, None)[0]
    leaf = ex.child(n1, h)
    bank = kitchen.bank
    lik = np.array([g.pi(r.bit, tr.done) * g.pi(h.bit, tr.done | (1 << r.bit)) for g in bank.goals])
    assert generality(root, leaf) == pytest.approx(float(tr.belief @ lik), abs=1e-12)
    assert future_belief(leaf) == pytest.approx(lik / lik.sum(), abs=1e-12)
    j, terms = CdpCost(1.0, 10.0)(root, leaf)
    assert j == pytest.approx((1 - terms["G"]) + 10 * (1 - cosine(tr.belief, lik / lik.sum())))


def _start(root, n):
    from cdp_symbolic.planning.tree import Node

    return Node(root.state, root.done, root.belief, np.ones(n))


def test_human_model_follows_pi(furniture) -> None:
    ctx = Context(
        Tracker(furniture.task, furniture.bank),
        Expander(furniture.task, furniture.bank, TreeConfig()),
        0,
    )
    g = furniture.bank.goals[0]
    rng = np.random.default_rng(0)
    counts: dict[str, int] = {}
    for _ in range(3000):
        mv = human_step(ctx, 0, rng, 0.0)
        counts[mv.step] = counts.get(mv.step, 0) + 1
    dist = g.distribution(0)
    for bit, p in dist.items():
        assert abs(counts.get(furniture.bank.vocab.steps[bit], 0) / 3000 - p) < 0.04


def test_runner_is_deterministic_and_independent_of_workers(furniture) -> None:
    jobs = plan_jobs(["cdp", "passive"], len(furniture.bank), 2)
    one = run_jobs(furniture.task, furniture.bank, jobs, seed=3, workers=1)
    two = run_jobs(furniture.task, furniture.bank, jobs, seed=3, workers=2)
    dump = [json.dumps(e.to_json(), sort_keys=True) for e in one]
    assert dump == [json.dumps(e.to_json(), sort_keys=True) for e in two]


def test_ngram_human_model_runs_and_is_deterministic(furniture) -> None:
    from cdp_symbolic.planning.tree import HumanModel

    jobs = plan_jobs(["cdp"], len(furniture.bank), 1)
    from cdp_symbolic.evaluation.options import EvalOptions

    opts = EvalOptions(human_model=HumanModel.NGRAM)
    a = run_jobs(furniture.task, furniture.bank, jobs, 4, options=opts)
    b = run_jobs(furniture.task, furniture.bank, jobs, 4, options=opts)
    assert [e.to_json() for e in a] == [e.to_json() for e in b]


@pytest.mark.parametrize("model", ["mixture", "map", "sampled", "ngram"])
def test_every_human_model_expands_live_replies(kitchen, model) -> None:
    from cdp_symbolic.evaluation.runner import fit_ngram
    from cdp_symbolic.planning.tree import HumanModel

    tr = _root(kitchen, [("human", "(gather oats)"), ("robot", "(gather yogurt)")])
    cfg = TreeConfig(depth=2, robot_top=3, human_top=3, human_model=HumanModel(model))
    ex = Expander(
        kitchen.task,
        kitchen.bank,
        cfg,
        ngram=fit_ngram(kitchen.bank, 0, samples=50) if model == "ngram" else None,
    )
    history = tuple(t.step for t in tr.history)
    node = _start(Root(tr.state, tr.done, tr.belief), len(kitchen.bank))
    replies = ex.human_moves(node, np.random.default_rng(0), history)
    assert 0 < len(replies) <= 3
    live = tr.belief > 0
    for m in replies:
        assert m.agent == "human" and not (tr.done >> m.bit) & 1
        if model != "ngram":  # exact models: a step some live goal would take next
            assert (kitchen.bank.likelihood(m.bit, tr.done)[live] > 0).any()
