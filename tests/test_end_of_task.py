"""The end of the task (issue 15, item 0): a finished goal takes a virtual "done" move
of probability 1, so no method avoids finishing the likely goal because the horizon
runs past it."""

from __future__ import annotations

import numpy as np
import pytest

from cdp_symbolic.baselines.registry import METHODS
from cdp_symbolic.inference.tracker import Tracker
from cdp_symbolic.planning import CdpCost, Expander, Root, TreeConfig, search
from cdp_symbolic.scenarios.collab import Context

PLAIN = [
    "(gather measuring_cup)",
    "(collect_water measuring_cup)",
    "(gather oats)",
    "(gather salt)",
    "(turn_on stove)",
    "(pour water pan)",
    "(pour oats pan)",
    "(pour salt pan)",
    "(cook oats)",
    "(gather bowl)",
    "(gather eating_spoon)",
]


@pytest.fixture(scope="module")
def serve_left(kitchen):
    """Plain Oatmeal with only (serve pan) left; b = 0.75, Chocolate Oatmeal 0.17."""
    tr = Tracker(kitchen.task, kitchen.bank)
    for i, s in enumerate(PLAIN):
        tr.apply("human" if i % 2 == 0 else "robot", s)
    return tr


def test_the_issue_case_has_its_beliefs(kitchen, serve_left) -> None:
    b = serve_left.belief
    assert b[kitchen.bank.index("Plain Oatmeal")] == pytest.approx(0.75, abs=0.01)
    assert b[kitchen.bank.index("Chocolate Oatmeal")] == pytest.approx(0.17, abs=0.01)


@pytest.mark.parametrize(
    "name",
    [
        "cdp",
        "cdp-general",
        "generality-only",
        "similarity-only",
        "igm-best-leaf",
        "igm-original",
        "recursive-bayes",
        "bd-original",
    ],
)
def test_every_planner_serves_plain_oatmeal(kitchen, serve_left, name) -> None:
    m = METHODS[name]
    ctx = Context(serve_left.copy(), Expander(kitchen.task, kitchen.bank, m.tree))
    dec = m.build(kitchen.bank).decide(ctx, np.random.default_rng(0))
    assert dec.move is not None and dec.move.step == "(serve pan)"
    # strictly: the cost decides, not the candidate order
    assert dec.considered[0][0] == "(serve pan)"
    assert dec.considered[1][1] > dec.considered[0][1]
    assert dec.terms["ties"] == 1


def test_serving_scores_the_done_leaf_by_hand(kitchen, serve_left) -> None:
    """The path (serve pan) ends Plain Oatmeal: G = b(Plain) * pi_Plain(serve | D) = b(Plain),
    bel(F) = the unit vector of Plain, J = (1 - G) + 10 (1 - b(Plain) / |b|)."""
    tr = serve_left
    bank = kitchen.bank
    plain = bank.index("Plain Oatmeal")
    plan = search(
        Expander(kitchen.task, bank, TreeConfig(depth=4)),
        Root(tr.state, tr.done, tr.belief),
        CdpCost(1.0, 10.0),
    )
    b = tr.belief
    g = b[plain]
    j = (1 - g) + 10 * (1 - b[plain] / np.linalg.norm(b))
    assert plan.move.step == "(serve pan)"
    assert plan.cost == pytest.approx(j, abs=1e-12)
    assert plan.terms["G"] == pytest.approx(g, abs=1e-12)


def test_done_leaf_gives_unfinished_goals_zero(kitchen, serve_left) -> None:
    tr = serve_left
    ex = Expander(kitchen.task, kitchen.bank, TreeConfig(depth=4))
    from cdp_symbolic.planning.tree import Node

    start = Node(tr.state, tr.done, tr.belief, np.ones(len(kitchen.bank)))
    serve = next(m for m in ex.robot_moves(start) if m.step == "(serve pan)")
    after = ex.child(start, serve)
    leaf = ex.done_leaf(after, 1)
    assert leaf is not None and leaf.tail == ("human", "robot", "human")
    plain = kitchen.bank.index("Plain Oatmeal")
    assert np.flatnonzero(leaf.lik).tolist() == [plain]
    assert leaf.belief[plain] == pytest.approx(1.0)
    # any real step after Plain Oatmeal is finished has probability 0 under it
    for m in ex.human_moves(after, None):
        assert ex.child(after, m).lik[plain] == 0.0
    assert ex.done_leaf(start, 0) is None  # nothing finished on an empty path


def test_a_learned_belief_sees_the_human_steps_only(kitchen) -> None:
    """Paper Sec. 4: bel(H^{0:t-1}) is over the human's actions; the robot's own
    (gather chocolate_chips) is no evidence (issue 15, item 3)."""
    seen: list[list[str]] = []

    def predictor(steps: list[str]) -> np.ndarray:
        seen.append(list(steps))
        return np.full(len(kitchen.bank), 1.0 / len(kitchen.bank))

    tr = Tracker(kitchen.task, kitchen.bank, predictor=predictor)
    tr.apply("human", "(gather oats)")
    tr.apply("robot", "(gather chocolate_chips)")
    tr.apply("human", "(gather salt)")
    assert seen == [["(gather oats)"], ["(gather oats)", "(gather salt)"]]
