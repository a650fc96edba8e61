"""The hide-and-seek session (issue 21): a person is the hider, the seeker a method.

* every method's ``cdp eval`` episodes replay move for move through a session (the
  hider's and the seeker's), with the same record;
* the hider's view holds exactly what its field of view shows (brute force over the
  free cells), the seeker only when in view;
* a person's session resumes exactly at every turn; refused moves change nothing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.scenarios.hide_seek import experiment as ex
from cdp_symbolic.scenarios.hide_seek.game import Scenario, load_scenario
from cdp_symbolic.session import HideSeekSession, IllegalMove, open_session
from cdp_symbolic.session.hide_seek import move_name

ROOT = Path(__file__).resolve().parent.parent
MAP = ROOT / "domains/hide_and_seek/small-dense-room"


@pytest.fixture(scope="module")
def small() -> Scenario:
    return load_scenario(MAP)


def _turns(rec: ex.Record) -> list[tuple[str, str]]:
    """A record's moves as session turns."""
    out = []
    hider, seeker = rec.result.start
    for f in rec.result.trace:
        out.append(("hider", move_name(hider.cell, f.hider.cell)))
        if f.seeker_action is not None:
            out.append(("seeker", move_name(seeker.cell, f.seeker.cell)))
        hider, seeker = f.hider, f.seeker
    return out


def test_every_methods_eval_episodes_replay_through_a_session(small) -> None:
    draws = ex.draw_episodes(small, 4, 3)
    records = ex.run_experiment(small, ex.METHODS, draws, 3, max_steps=40)
    for rec in records:
        turns = _turns(rec)
        s = HideSeekSession.resume(
            small, rec.method, None, 3, None, turns, True, rec.draw.episode, max_steps=40
        )
        assert s.finished and s.done == turns
        assert s.record() == rec
        assert ex.record_json(small, s.record()) == ex.record_json(small, rec)
        assert s.metrics() == {
            "caught": rec.result.caught,
            "steps": rec.result.steps,
            "sightings": rec.result.sightings,
        }


def test_a_stored_turn_that_does_not_replay_is_refused(small) -> None:
    (draw,) = ex.draw_episodes(small, 1, 0)
    rec = ex.play(small, "cdp", draw, 0, 10)
    turns = _turns(rec)
    s = HideSeekSession(small, "cdp", None, 0, None, True, 0)
    wrong = next(m for m in s.legal("hider") if m != turns[0][1])
    with pytest.raises(IllegalMove, match="does not replay"):
        HideSeekSession.resume(small, "cdp", None, 0, None, [("hider", wrong)], True, 0)
    with pytest.raises(IllegalMove, match="out of turn"):
        HideSeekSession.resume(small, "cdp", None, 0, None, [("seeker", "N")], True, 0)


def _view_by_brute_force(s: HideSeekSession) -> tuple[set, dict | None]:
    c = s.chase
    world = c.world
    seen = {cell for cell in world.grid.free if world.sees(c.hider.pose, cell)}
    seeker = c.seeker_pose if c.seeker_pose.cell in seen else None
    return seen, seeker


def _person_plays(s: HideSeekSession, rng: np.random.Generator, steps: int) -> list:
    views = []
    while not s.finished and len(s.done) < steps:
        if s.turn == "hider":
            view = s.hider_view()
            views.append(view)
            seen, seeker = _view_by_brute_force(s)
            assert {tuple(v) for v in view["visible"]} == seen
            if seeker is None:
                assert view["seeker"] is None
            else:
                assert view["seeker"]["cell"] == f"c{seeker.cell[0]:02d}_{seeker.cell[1]:02d}"
            assert view["legal"] == s.legal("hider")
            legal_cells = s.chase.world.moves(s.chase.hider.cell)
            assert sorted(move_name(s.chase.hider.cell, d) for d in legal_cells) == view["legal"]
            assert set(view) == {
                "rows",
                "cols",
                "t",
                "max_steps",
                "hider",
                "visible",
                "seeker",
                "legal",
                "finished",
                "caught",
            }
            s.observe("hider", view["legal"][int(rng.integers(len(view["legal"])))])
        else:
            s.robot_turn()
    return views


def test_the_hider_sees_only_its_view(small) -> None:
    hidden = shown = 0
    for trial in range(3):
        s = HideSeekSession(small, "cdp", None, 1, None, False, trial, max_steps=30)
        for v in _person_plays(s, np.random.default_rng(trial), 60):
            hidden += v["seeker"] is None
            shown += v["seeker"] is not None
    assert hidden and shown  # both cases were checked


def test_a_persons_session_resumes_exactly_at_every_turn(small) -> None:
    for method in ex.METHODS:
        s = HideSeekSession(small, method, None, 2, None, False, 1, max_steps=25)
        proposals = {}
        rng = np.random.default_rng(5)
        while not s.finished:
            if s.turn == "hider":
                legal = s.legal("hider")
                s.observe("hider", legal[int(rng.integers(len(legal)))])
            else:
                k = len(s.done)
                proposals[k] = s.robot_turn()
        turns = s.done
        assert proposals
        for k in range(len(turns) + 1):
            r = HideSeekSession.resume(
                small, method, None, 2, None, turns[:k], False, 1, max_steps=25
            )
            assert r.done == turns[:k]
            if k in proposals:
                assert r.propose() == proposals[k], (method, k)
        assert r.record() == s.record()


def test_refused_moves_change_nothing(small) -> None:
    s = HideSeekSession(small, "cdp", None, 0, None, False, 0)
    c = s.chase

    def snap():
        return (s.turn, s.done, c.state, c.t, c.hider, c.seeker_pose, s.hider_view())

    before = snap()
    illegal = sorted({"N", "NE", "E", "SE", "S", "SW", "W", "NW"} - set(s.legal("hider")))
    cases = [("hider", "up-ish"), ("seeker", s.legal("seeker")[0]), ("ghost", "N")]
    cases += [("hider", m) for m in illegal[:2]]
    for agent, step in cases:
        with pytest.raises(IllegalMove):
            s.observe(agent, step)
        assert snap() == before
    with pytest.raises(IllegalMove):
        s.propose()  # the hider's turn
    with pytest.raises(IllegalMove):
        s.human_turn()  # a person's session
    s.observe("hider", s.legal("hider")[0].lower())  # names are case-blind
    assert s.turn == "seeker" and s.propose() is s.propose()
    with pytest.raises(IllegalMove):
        s.observe("hider", "stay")  # the seeker's turn
    p = s.robot_turn()
    assert p.step in {"N", "NE", "E", "SE", "S", "SW", "W", "NW", "stay"}
    assert "\n" not in p.why and s.turn == "hider"


def test_a_finished_session_refuses_moves(small) -> None:
    s = HideSeekSession(small, "cdp", None, 0, None, True, 0, max_steps=3)
    while not s.finished:
        s.human_turn() if s.turn == "hider" else s.robot_turn()
    assert s.chase.t == 3 or s.chase.caught
    for call in (lambda: s.observe("hider", "stay"), s.propose, s.robot_turn, s.human_turn):
        with pytest.raises(IllegalMove, match="finished|simulated"):
            call()


def test_open_session_picks_the_scenario(small, kitchen) -> None:
    assert isinstance(open_session(small, "cdp"), HideSeekSession)
    assert isinstance(open_session(str(MAP), "min-distance"), HideSeekSession)
    assert open_session(kitchen, "cdp").turn == "human"
    with pytest.raises(CdpInputError, match="unknown seeker"):
        open_session(small, "cpd")
    with pytest.raises(CdpInputError, match="unknown hider strategy"):
        HideSeekSession(small, "cdp", None, 0, "nowhere", True)


def test_an_outside_agent_moves_the_seeker_after_the_method_decides(small) -> None:
    """``observe("seeker", move)``: the method's own move gives the method's episode;
    any other legal move is applied after the method decided (its belief and draws
    advance as in ``cdp eval``); refused moves change nothing."""
    for method in ("cdp", "random-explore"):
        ref = HideSeekSession(small, method, None, 4, None, True, 0, max_steps=30)
        told = HideSeekSession(small, method, None, 4, None, True, 0, max_steps=30)
        while not ref.finished:
            if ref.turn == "hider":
                assert ref.human_turn() == told.human_turn()
                continue
            told.observe("seeker", ref.robot_turn().step.lower())
            assert told.belief() == ref.belief()
        assert told.finished and told.done == ref.done and told.record() == ref.record()
    s = HideSeekSession(small, "cdp", None, 1, None, True, 0, max_steps=30)
    s.human_turn()
    decided = s.propose()
    other = next(m for m in s.legal("seeker") if m != decided.step)
    c = s.chase
    before = (c.state, c.t, c.seeker_pose, s.done, c.pending)
    for bad in (
        "NNE",
        *sorted({"N", "NE", "E", "SE", "S", "SW", "W", "NW"} - set(s.legal("seeker"))),
    ):
        with pytest.raises(IllegalMove):
            s.observe("seeker", bad)
        assert (c.state, c.t, c.seeker_pose, s.done, c.pending) == before
    with pytest.raises(IllegalMove, match="seeker's turn"):
        s.observe("hider", "stay")
    src = c.seeker_pose.cell
    s.observe("seeker", other)
    assert move_name(src, c.seeker_pose.cell) == other
    assert s.done[-1] == ("seeker", other) and c.pending is None
    # the method decided as it does when it moves: the same belief and random stream
    ref = HideSeekSession(small, "cdp", None, 1, None, True, 0, max_steps=30)
    ref.human_turn()
    assert ref.robot_turn() == decided
    assert s.belief() == ref.belief()
    assert c.rng.bit_generator.state == ref.chase.rng.bit_generator.state
    assert s.turn == "hider" or s.finished
    with pytest.raises(IllegalMove):
        s.observe("seeker", "stay")  # the hider's turn now
