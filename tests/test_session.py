"""The collaborative session (issue 21): the one loop behind ``cdp eval`` and live play.

* every method's eval episodes, replayed through a live session (the human's steps
  observed, the robot's proposed), give the same turns, terms and metrics;
* resume at every turn rebuilds the exact state, random streams included, so the next
  proposal and the rest of the episode equal the uninterrupted session's;
* refused steps change nothing; the reasons agree with the belief, M and the planner.
"""

from __future__ import annotations

import numpy as np
import pytest

from cdp_symbolic.baselines.registry import METHODS
from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.evaluation.metrics import episode_metrics
from cdp_symbolic.evaluation.options import EvalOptions, Ties
from cdp_symbolic.evaluation.runner import Job, run_here
from cdp_symbolic.inference.belief import top_k
from cdp_symbolic.inference.cdp import History, score
from cdp_symbolic.inference.tracker import Tracker
from cdp_symbolic.session import CollabSession, IllegalMove, Workbench

# every method on a few goals of each domain (the expensive expectimax methods included)
GOALS = {"kitchen": (4,), "furniture": (0, 1, 2)}


def _snapshot(s: CollabSession) -> tuple:
    tr = s.play.ctx.tracker
    return (s.turn, list(s.done), tr.state, tr.done, tr.belief.tobytes(), s.finished)


def _replay_live(dom, ep, method: str, options: EvalOptions, seed: int, goal: int, wb=None):
    """Episode ``ep`` of ``cdp eval`` replayed with a live human: observe the human's
    steps, let the robot propose and act."""
    s = CollabSession(dom, method, options, seed, goal, trial=ep.trial, workbench=wb)
    for t in ep.turns:
        assert not s.finished
        if t.agent == s.human:
            assert s.turn == "human"
            s.observe("human", t.step)
        else:
            assert s.turn == "robot"
            p = s.robot_turn()
            assert p.step == t.step, (method, t.t)
    assert s.finished
    return s


@pytest.mark.parametrize("which", sorted(GOALS))
def test_every_methods_eval_episodes_replay_through_a_live_session(which, request) -> None:
    dom = request.getfixturevalue(which)
    options = EvalOptions()
    jobs = [Job(m, g, 0) for m in METHODS for g in GOALS[which]]
    episodes = run_here(dom.task, dom.bank, jobs, 3, options)
    wb = Workbench(dom.task, dom.bank, options, 3)
    for job, ep in zip(jobs, episodes, strict=True):
        s = _replay_live(dom, ep, job.method, options, 3, job.goal, wb)
        live = s.episode()
        assert live.to_json() == ep.to_json(), job
        assert s.metrics() == episode_metrics(ep)


def test_a_simulated_session_is_the_eval_episode(kitchen) -> None:
    options = EvalOptions(epsilon=0.1, switch_prob=0.3, ties=Ties.RANDOM)
    (ep,) = run_here(kitchen.task, kitchen.bank, [Job("cdp", 5, 2)], 7, options)
    s = CollabSession(kitchen, "cdp", options, 7, kitchen.bank.names[5], True, 2)
    while not s.finished:
        s.human_turn() if s.turn == "human" else s.robot_turn()
    assert s.episode().to_json() == ep.to_json()
    assert s.done == [(t.agent, t.step) for t in ep.turns]


def _full(dom, method, options, seed, goal, trial, simulated):
    """An uninterrupted simulated session: the proposal before each robot turn."""
    s = CollabSession(dom, method, options, seed, goal, simulated, trial)
    proposals = {}
    while not s.finished:
        if s.turn == "human":
            s.human_turn()
        else:
            proposals[len(s.done)] = s.propose()
            s.robot_turn()
    return s, proposals


@pytest.mark.parametrize(
    ("method", "options", "goal", "trial"),
    [
        ("cdp", EvalOptions(ties=Ties.RANDOM, epsilon=0.2, switch_prob=0.4), 3, 1),
        ("igm-best-leaf", EvalOptions(ties=Ties.RANDOM, switch_at=2), 8, 0),
        ("bd-original", EvalOptions(ties=Ties.RANDOM, epsilon=0.1), 0, 0),
        ("passive", EvalOptions(epsilon=0.3), 1, 4),
    ],
)
def test_resume_at_every_turn_is_exact(furniture, method, options, goal, trial) -> None:
    goal = goal % len(furniture.bank)
    full, proposals = _full(furniture, method, options, 11, goal, trial, True)
    turns = full.done
    assert len(turns) >= 4
    for k in range(len(turns) + 1):
        s = CollabSession.resume(furniture, method, options, 11, goal, turns[:k], True, trial)
        assert s.done == turns[:k]
        if k in proposals:
            assert s.propose() == proposals[k], k
        while not s.finished:
            s.human_turn() if s.turn == "human" else s.robot_turn()
        assert s.episode().to_json() == full.episode().to_json(), k


def test_resume_of_a_live_session_is_exact(kitchen) -> None:
    # a live human (goal unknown to the robot) and random ties: the tie stream must
    # advance on resume exactly as it did
    options = EvalOptions(ties=Ties.RANDOM)
    sim, _ = _full(kitchen, "cdp", options, 5, 6, 0, True)
    live = CollabSession(kitchen, "cdp", options, 5, None)
    proposals, human = {}, iter(st for a, st in sim.done if a == sim.human)
    while not live.finished:
        if live.turn == "human":
            live.observe("human", next(human))
        else:
            k = len(live.done)
            proposals[k] = live.robot_turn()
    turns = live.done
    assert len(proposals) >= 3
    for k in range(len(turns) + 1):
        r = CollabSession.resume(kitchen, "cdp", options, 5, None, turns[:k])
        assert r.done == turns[:k]
        if k in proposals:
            assert r.propose() == proposals[k], k
    assert r.finished and r.metrics() == live.metrics()


def test_resume_refuses_a_turn_that_does_not_replay(furniture) -> None:
    full, _ = _full(furniture, "cdp", EvalOptions(), 0, 0, 0, True)
    turns = list(full.done)
    human = next(i for i, (a, _) in enumerate(turns) if a == full.human)
    other = next(
        st
        for st in CollabSession(furniture, "cdp", None, 0, 0).legal("human")
        if st != turns[human][1]
    )
    bad = [*turns[:human], (turns[human][0], other)]
    with pytest.raises(IllegalMove, match="not the simulated human's draw"):
        CollabSession.resume(furniture, "cdp", None, 0, 0, bad, True)
    with pytest.raises(IllegalMove, match="out of turn"):
        CollabSession.resume(furniture, "cdp", None, 0, 0, [("robot", None)])


def test_refused_steps_change_nothing(kitchen) -> None:
    s = CollabSession(kitchen, "cdp", None, 0, "Plain Parfait")
    before = _snapshot(s)
    legal = s.legal("human")
    assert legal == sorted(legal) and legal
    robot_only = sorted(set(s.legal("robot")) - set(legal))
    cases = [
        ("human", "(gather unicorn)"),  # unknown step
        ("human", "gather oats"),  # not a step
        ("robot", legal[0]),  # not the robot's turn
        ("wizard", legal[0]),  # no such agent
    ]
    if robot_only:
        cases.append(("human", robot_only[0]))
    for agent, step in cases:
        with pytest.raises(IllegalMove):
            s.observe(agent, step)
        assert _snapshot(s) == before
    with pytest.raises(IllegalMove):
        s.propose()  # the human's turn
    with pytest.raises(IllegalMove):
        s.human_turn()  # not simulated
    s.observe("human", "( gather   oats )")  # spacing is normalised
    assert s.done == [("human", "(gather oats)")]
    before = _snapshot(s)
    for agent, step in [("human", legal[1]), ("robot", "(gather oats)")]:
        with pytest.raises(IllegalMove):
            s.observe(agent, step)  # the robot's turn / already done
        assert _snapshot(s) == before
    assert issubclass(IllegalMove, CdpInputError)


def test_a_finished_session_refuses_everything(furniture) -> None:
    s, _ = _full(furniture, "oracle", EvalOptions(), 0, 0, 0, True)
    assert s.finished
    before = _snapshot(s)
    for call in (
        lambda: s.observe(s.turn, (s.legal(s.turn) or ["(x)"])[0]),
        s.propose,
        s.robot_turn,
        s.human_turn,
    ):
        with pytest.raises(IllegalMove, match="finished"):
            call()
        assert _snapshot(s) == before


def test_the_proposal_and_its_reasons(kitchen) -> None:
    s = CollabSession(kitchen, "cdp", None, 0, "Fruit Parfait")
    s.observe("human", "(gather yogurt)")
    p = s.propose()
    assert s.propose() is p  # asked twice: decided once
    tr = s.play.ctx.tracker
    b = np.array(list(s.belief().values()))
    assert b.sum() == pytest.approx(1.0)
    ref = Tracker(kitchen.task, kitchen.bank)
    ref.apply("human", "(gather yogurt)")
    assert np.array_equal(b, ref.belief)
    assert list(p.belief_top) == top_k(kitchen.bank, tr.belief, 3)
    assert p.M == score(kitchen.bank, tr.done, tr.belief, "tv", History.CONDITIONED)
    considered = s.play.pending.considered
    best = min(v for _, v in considered)
    assert p.step in s.legal("robot")
    assert p.chosen_terms["cost"] == pytest.approx(best)
    assert p.runner_up is not None and p.runner_up[0] != p.step
    assert p.runner_up[1]["cost"] == next(v for st, v in considered if st != p.step)
    assert p.runner_up[1]["cost"] >= best
    # RHP records the runner-up's own leaf terms (Eq. 11's G and cos), not only its cost
    assert {"G", "cos"} <= set(p.runner_up[1])
    assert p.step in p.why and "\n" not in p.why
    s.robot_turn()
    assert s.done[-1] == ("robot", p.step)
    assert s.episode().turns[-1].terms == s.play.raw[-1][4]


def test_a_robot_stack_may_take_another_step_or_pass(kitchen) -> None:
    s = CollabSession(kitchen, "cdp", None, 0, None)
    s.observe("human", "(gather oats)")
    p = s.propose()
    other = next(st for st in s.legal("robot") if st != p.step)
    s.observe("robot", other)
    assert s.done[-1] == ("robot", other)
    assert s.episode().turns[-1].terms == {}  # not the planner's choice: no terms
    s.observe("human", s.legal("human")[0])
    s.observe("robot", None)  # a pass, never proposed
    assert s.done[-1] == ("robot", None) and s.turn == "human"
    # told or proposed, every robot turn is decided: a resumed session goes on alike
    options = EvalOptions(ties=Ties.RANDOM)
    a = CollabSession(kitchen, "cdp", options, 1, None)
    for _ in range(3):
        a.observe("human", a.legal("human")[0])
        a.observe("robot", a.legal("robot")[-1])  # the stack's own choice, not proposed
    a.observe("human", a.legal("human")[0])
    b = CollabSession.resume(kitchen, "cdp", options, 1, None, a.done)
    assert b.done == a.done and b.propose() == a.propose()


def test_an_unknown_goal_finishes_when_a_possible_goal_is_complete(furniture) -> None:
    sim, _ = _full(furniture, "passive", EvalOptions(), 0, 1, 0, True)
    s = CollabSession(furniture, "passive", None, 0, None)
    for a, st in sim.done:
        if a == s.human:
            s.observe("human", st)
        else:
            s.robot_turn()
        if s.finished:
            break
    assert s.finished
    ep = s.episode()
    g = furniture.bank.index(ep.goal)
    assert furniture.bank.goals[g].is_complete(s.play.ctx.tracker.done)
    assert s.belief()[ep.goal] > 0


def test_bad_arguments_are_input_errors(kitchen) -> None:
    with pytest.raises(CdpInputError, match="did you mean cdp"):
        CollabSession(kitchen, "cpd", None, 0)
    with pytest.raises(CdpInputError, match="unknown goal"):
        CollabSession(kitchen, "cdp", None, 0, "Plain Parfai")
    with pytest.raises(CdpInputError, match="needs a goal"):
        CollabSession(kitchen, "cdp", None, 0, None, simulated_human=True)
    with pytest.raises(CdpInputError, match="oracle"):
        CollabSession(kitchen, "oracle", None, 0, None)
    # an old alias is accepted
    assert CollabSession(kitchen, "igm", None, 0).method == "igm-best-leaf"


def test_a_fresh_search_cache_changes_no_decision(furniture, monkeypatch) -> None:
    import cdp_symbolic.session.collab as sc

    jobs = [Job(m, g, 0) for m in ("cdp", "igm-best-leaf", "expect-cdp") for g in (0, 1, 2)]
    shared = run_here(furniture.task, furniture.bank, jobs, 1)
    monkeypatch.setattr(sc, "CACHE_LIMIT", 0)  # every session starts a fresh cache
    wb = Workbench(furniture.task, furniture.bank, EvalOptions(), 1)
    fresh = run_here(furniture.task, furniture.bank, jobs, 1)
    assert [e.to_json() for e in fresh] == [e.to_json() for e in shared]
    first = wb.expander("cdp")
    assert wb.expander("cdp") is first  # an empty cache is kept
    CollabSession(furniture, "cdp", None, 1, 0, True, workbench=wb).human_turn()
    s = CollabSession(furniture, "cdp", None, 1, 0, True, workbench=wb)
    s.human_turn()
    s.robot_turn()  # the search filled the cache
    assert wb.expander("cdp") is not first


def test_proposed_step_is_proposes_step_and_draws_nothing(kitchen) -> None:
    """``proposed_step()`` (no reasons) gives ``propose().step`` at every robot turn, and
    asking it first leaves the episode as it was."""
    options = EvalOptions()
    for method in ("cdp", "recursive-bayes"):
        a = CollabSession(kitchen, method, options, 2, 4, True, 0)
        b = CollabSession(kitchen, method, options, 2, 4, True, 0)
        while not a.finished:
            if a.turn == "human":
                with pytest.raises(IllegalMove):
                    a.proposed_step()
                assert a.human_turn() == b.human_turn()
                continue
            step = a.proposed_step()
            assert a.proposed_step() == step
            assert a.robot_turn().step == step == b.robot_turn().step
        assert a.episode() == b.episode()
        with pytest.raises(IllegalMove, match="finished"):
            a.proposed_step()
