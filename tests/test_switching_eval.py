"""The evaluation of a human who changes their mind (issue 14, docs/switching.md)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import cdp_symbolic.planning.tree as tree_mod
from cdp_symbolic.cli import main
from cdp_symbolic.evaluation.metrics import (
    detection,
    detection_delay,
    redetected,
    robot_wasted,
)
from cdp_symbolic.evaluation.options import EvalOptions
from cdp_symbolic.evaluation.report import results
from cdp_symbolic.evaluation.runner import Job, run_here
from cdp_symbolic.inference.belief import bayes, switch_prior, uniform
from cdp_symbolic.inference.tracker import Tracker
from cdp_symbolic.planning.tree import Expander, Node, TreeConfig
from cdp_symbolic.scenarios.collab import Episode, Switch, TurnRecord, switch_targets

METHODS = ("cdp", "recursive-bayes")


def _jobs(n_goals: int = 3) -> list[Job]:
    return [Job(m, g, 0) for m in METHODS for g in range(n_goals)]


def _dump(episodes: list[Episode]) -> list[str]:
    return [json.dumps(e.to_json(), sort_keys=True) for e in episodes]


def test_p0_is_the_run_without_switching_options(kitchen) -> None:
    before = run_here(kitchen.task, kitchen.bank, _jobs(), 0, EvalOptions())
    after = run_here(
        kitchen.task,
        kitchen.bank,
        _jobs(),
        0,
        EvalOptions(switch_prob=0.0, max_switches=1, hazard=None),
    )
    assert _dump(before) == _dump(after)
    assert all(not e.switches for e in after)
    assert "switches" not in after[0].to_json()
    assert EvalOptions(switch_prob=0.0).to_json() == EvalOptions().to_json()
    res = results(after, list(METHODS), {"seed": 0})
    assert all("switching" not in r for r in res["methods"].values())


def test_switch_at_2_switches_once_at_the_second_human_turn(kitchen) -> None:
    eps = run_here(kitchen.task, kitchen.bank, _jobs(4), 0, EvalOptions(switch_at=2))
    for e in eps:
        assert len(e.switches) == 1
        (w,) = e.switches
        assert w.human_turn == 2 and w.t == 3  # human, robot, then the switching human
        assert w.goal == e.goal != w.previous
        d = e.to_json()
        assert d["start_goal"] == w.previous and d["switches"][0]["goal"] == e.goal
    # the switch draws are the same for every method facing the same goal and trial
    by = {(e.method, e.trial, e.switches[0].previous): e.goal for e in eps}
    assert {k[1:]: v for k, v in by.items() if k[0] == "cdp"} == {
        k[1:]: v for k, v in by.items() if k[0] == "recursive-bayes"
    }


def test_switch_at_via_the_cli(kitchen, tmp_path) -> None:
    goal = kitchen.bank.names[0]
    with pytest.raises(SystemExit) as ex:
        main(
            [
                "eval",
                "domains/kitchen",
                "--methods",
                "cdp",
                "--trials",
                "2",
                "--goals",
                goal,
                "--switch-at",
                "2",
                "--hazard",
                "0.1",
                "--out",
                str(tmp_path),
            ]
        )
    assert ex.value.code == 0
    rows = [json.loads(x) for x in (tmp_path / "episodes.jsonl").read_text().splitlines()]
    assert len(rows) == 2
    assert all(len(r["switches"]) == 1 and r["switches"][0]["human_turn"] == 2 for r in rows)
    res = json.loads((tmp_path / "results.json").read_text())
    assert res["methods"]["cdp"]["switching"]["switched"] == 2
    assert res["config"]["options"]["hazard"] == 0.1
    assert "detection delay" in (tmp_path / "results.md").read_text()


def test_switch_prob_one_switches_at_the_first_turn_at_most_max(kitchen) -> None:
    eps = run_here(
        kitchen.task, kitchen.bank, _jobs(2), 0, EvalOptions(switch_prob=1.0, max_switches=2)
    )
    for e in eps:
        assert [w.human_turn for w in e.switches] == [1, 2]


def test_switch_targets_are_the_other_completable_goals(kitchen) -> None:
    bank = kitchen.bank
    assert switch_targets(bank, 0, 0) == list(range(1, len(bank)))


def _episode(
    turns: list[tuple[str, int, int | None, int]], switch_t: int | None, off: tuple[int, ...] = ()
) -> Episode:
    """(agent, rank, ahead, tied) per turn; a switch just before joint turn switch_t."""
    recs = tuple(
        TurnRecord(i + 1, a, "(s)", (("g", 1.0),), r, {}, (), ah, tied)
        for i, (a, r, ah, tied) in enumerate(turns)
    )
    sw = (Switch(switch_t, (switch_t + 1) // 2, "new", "old"),) if switch_t else ()
    return Episode("new", "m", 0, 3, recs, sw, off)


def test_detection_delay_hand_computed() -> None:
    # switch before turn 3; MAP wrong after human steps 1 and 2 of the new goal
    # (turns 3, 5), right after the 3rd (turn 7): delay 3. Robot turns never count,
    # nor do turns before the switch (turn 1 is right).
    h, r = "human", "robot"
    e = _episode(
        [
            (h, 1, 0, 1),
            (r, 1, 0, 1),
            (h, 2, 1, 1),
            (r, 1, 0, 1),
            (h, 3, 2, 1),
            (r, 2, 1, 1),
            (h, 1, 0, 1),
            (r, 1, 0, 1),
        ],
        3,
        off=(2, 6),
    )
    assert detection_delay(e) == 3 and redetected(e) == 1.0
    assert robot_wasted(e) == 2
    # never redetected: delay undefined, redetected 0
    e = _episode([(h, 2, 1, 1), (r, 2, 1, 1), (h, 2, 1, 1)], 1)
    assert detection(e) == (0.0, None) and detection_delay(e) is None
    # no switch: no detection metrics
    assert detection(_episode([(h, 1, 0, 1)], None)) is None


def test_detection_delay_ties_count_their_share() -> None:
    # step 1: tied with one other goal (credit 1/2); step 2: alone on top (credit 1):
    # E[delay] = 1 * 1/2 + 2 * 1/2 * 1 = 1.5, redetected 1
    h = "human"
    e = _episode([(h, 2, 0, 2), ("robot", 2, 0, 2), (h, 1, 0, 1)], 1)
    assert detection_delay(e) == pytest.approx(1.5) and redetected(e) == 1.0
    # only a tie of three, then the end: redetected 1/3, delay 1 given redetection
    e = _episode([(h, 3, 0, 3)], 1)
    assert redetected(e) == pytest.approx(1 / 3) and detection_delay(e) == pytest.approx(1.0)


def _children(ex: Expander, tr: Tracker) -> list[bytes]:
    root = Node(tr.state, tr.done, tr.belief, np.ones(len(ex.bank)))
    out = []
    for m in ex.moves(tr.state, tr.done, ex.human)[:6]:
        c = ex.child(root, m)
        out.append(c.belief.tobytes())
        out += [ex.child(c, r).belief.tobytes() for r in ex.moves(c.state, c.done, ex.human)[:4]]
    return out


def test_h0_tree_is_bit_identical_and_skips_the_prior(kitchen, monkeypatch) -> None:
    tr = Tracker(kitchen.task, kitchen.bank)
    tr.belief = np.linspace(1.0, 2.0, len(kitchen.bank))
    tr.belief /= tr.belief.sum()
    before = _children(Expander(kitchen.task, kitchen.bank, TreeConfig(depth=2)), tr)

    def boom(*_a: object) -> None:
        raise AssertionError("switch_prior called with h = 0")

    monkeypatch.setattr(tree_mod, "switch_prior", boom)
    after = _children(Expander(kitchen.task, kitchen.bank, TreeConfig(depth=2), hazard=0.0), tr)
    assert before == after


def test_tree_applies_the_switch_prior_before_a_human_step(kitchen) -> None:
    h = 0.2
    ex = Expander(kitchen.task, kitchen.bank, TreeConfig(depth=2), hazard=h)
    tr = Tracker(kitchen.task, kitchen.bank)
    b = uniform(kitchen.bank)
    b = b * np.arange(1, len(b) + 1)
    b /= b.sum()
    root = Node(tr.state, tr.done, b, np.ones(len(b)))
    m = ex.moves(tr.state, tr.done, ex.human)[0]
    want = bayes(switch_prior(b, h), ex.likelihood(m.bit, tr.done) * ex.unfinished(tr.done))
    np.testing.assert_allclose(ex.child(root, m).belief, want, rtol=0, atol=1e-15)
    robot = ex.moves(tr.state, tr.done, ex.robot)[0]
    assert ex.child(root, robot).belief is b  # robot steps: no evidence, no switch


def test_belief_around_the_switch_is_the_filter_replayed(kitchen) -> None:
    from cdp_symbolic.evaluation.switch_plot import belief_around_switch, switch_chart

    opts = EvalOptions(switch_at=3, hazard=0.1)
    eps = run_here(kitchen.task, kitchen.bank, _jobs(2), 0, opts)
    trace = belief_around_switch(kitchen.task, kitchen.bank, eps, 0.1, 0.0)
    assert set(trace) == {e.method for e in eps}
    # one episode by hand: the filter replayed, read after each human step
    ep = eps[0]
    last = ep.switches[-1]
    tr = Tracker(kitchen.task, kitchen.bank, hazard=0.1)
    new_at: dict[int, float] = {}
    k = 0
    for turn in ep.turns:
        if turn.step is None:
            continue
        tr.apply(turn.agent, turn.step)
        if turn.agent == "human":
            k += 1
            new_at[k - last.human_turn + 1] = float(tr.belief[kitchen.bank.index(last.goal)])
    one = belief_around_switch(kitchen.task, kitchen.bank, [ep], 0.1, 0.0)[ep.method]
    assert one["offsets"][0] == -1 and all(n == 1 for n in one["episodes"])  # k=1: 1 - 3 + 1
    for off, b in zip(one["offsets"], one["new"], strict=True):
        assert b == new_at[off]
    assert switch_chart(trace, "t")[:8] == b"\x89PNG\r\n\x1a\n"
