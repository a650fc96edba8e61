"""The PettingZoo and Gymnasium envs (issue 23 item 1).

* PettingZoo's ``api_test`` and ``seed_test`` on the kitchen, furniture and a map;
  Gymnasium's ``check_env`` on both seat views;
* driving the robot seat with the robot steps of ``cdp eval``'s episode gives that
  episode (turns, terms, metrics) and rewards that sum to ``-extra_steps``; the same for
  the seeker seat against ``cdp eval``'s hide-and-seek records;
* a masked random rollout of 1,000 steps: masks are the session's legal steps, the
  infos' belief and M are the exact filter's and ``score``'s on the history;
* the registered ids, the lazy import and the missing extra's one line.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pettingzoo", reason="the envs extra (pettingzoo) is not installed")
pytest.importorskip("gymnasium", reason="the envs extra (gymnasium) is not installed")

import gymnasium  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402
from pettingzoo.test import api_test, render_test, seed_test  # noqa: E402

from cdp_symbolic.envs import (  # noqa: E402
    MOVES,
    PASS,
    CollabEnv,
    HideSeekEnv,
    RobotSeatEnv,
    SeekerSeatEnv,
)
from cdp_symbolic.errors import CdpInputError  # noqa: E402
from cdp_symbolic.evaluation.metrics import episode_metrics  # noqa: E402
from cdp_symbolic.evaluation.options import EvalOptions, Ties  # noqa: E402
from cdp_symbolic.evaluation.runner import Job, run_here  # noqa: E402
from cdp_symbolic.inference.cdp import History, score  # noqa: E402
from cdp_symbolic.inference.tracker import Tracker  # noqa: E402
from cdp_symbolic.scenarios.hide_seek import experiment as ex  # noqa: E402
from cdp_symbolic.scenarios.hide_seek.game import load_scenario  # noqa: E402
from cdp_symbolic.session.hide_seek import move_name  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
MAP = ROOT / "domains/hide_and_seek/small-dense-room"


@pytest.fixture(scope="module")
def small():
    return load_scenario(MAP)


# -- the PettingZoo and Gymnasium checkers ------------------------------------------


@pytest.mark.parametrize("which", ["kitchen", "furniture"])
def test_collab_env_passes_pettingzoo_api_and_seed_tests(which, request) -> None:
    dom = request.getfixturevalue(which)
    api_test(CollabEnv(domain=dom, goal="random"), num_cycles=300)
    api_test(CollabEnv(domain=dom, goal=None), num_cycles=100)
    seed_test(lambda: CollabEnv(domain=dom, goal="random"), num_cycles=100)


def test_hide_seek_env_passes_pettingzoo_api_and_seed_tests(small) -> None:
    api_test(HideSeekEnv(scenario=small, max_steps=30), num_cycles=200)
    seed_test(lambda: HideSeekEnv(scenario=small, max_steps=30), num_cycles=100)


def test_seat_views_pass_gymnasium_check_env(furniture, small) -> None:
    # through gymnasium.make, so that check_env can test the render mode too
    check_env(gymnasium.make("cdp/Collab-v0", domain=furniture).unwrapped)
    check_env(gymnasium.make("cdp/HideSeek-v0", scenario=small, max_steps=30).unwrapped)
    assert isinstance(RobotSeatEnv(domain=furniture), gymnasium.Env)
    assert isinstance(SeekerSeatEnv(scenario=small), gymnasium.Env)


def test_aec_envs_render(kitchen, small) -> None:
    # render_test builds a first env with render_mode="human" only to read the metadata;
    # the envs have no human mode (library code never prints): ansi only
    def mode(m):
        return None if m == "human" else m

    render_test(
        lambda render_mode=None: CollabEnv(domain=kitchen, goal=0, render_mode=mode(render_mode))
    )
    render_test(lambda render_mode=None: HideSeekEnv(scenario=small, render_mode=mode(render_mode)))


# -- the same trajectory as cdp eval ------------------------------------------------


def _drive_robot_seat(env: RobotSeatEnv, ep, seed: int) -> float:
    """Step the seat with the robot steps of ``ep``; the summed reward."""
    core = env.core
    obs, info = env.reset(seed=seed)
    total, terminated = 0.0, False
    robot_steps = [t.step for t in ep.turns if t.agent != ep.human]
    for step in robot_steps:
        assert not terminated
        a = core.index[PASS if step is None else step]
        assert obs["action_mask"][a] == 1
        assert info["proposal"] == a  # the method proposes the step cdp eval's robot took
        obs, r, terminated, truncated, info = env.step(a)
        assert not truncated and not info["illegal"]
        total += r
    assert terminated
    return total


@pytest.mark.parametrize("which", ["kitchen", "furniture"])
def test_robot_seat_driven_with_eval_robot_steps_is_the_eval_episode(which, request) -> None:
    dom = request.getfixturevalue(which)
    options = EvalOptions(epsilon=0.1, switch_prob=0.3, ties=Ties.RANDOM)
    goals = (0, 5) if which == "kitchen" else (0, 1, 2)
    methods = ("cdp", "passive", "recursive-bayes")
    jobs = [Job(m, g, t) for m in methods for g in goals for t in (0, 2)]
    episodes = run_here(dom.task, dom.bank, jobs, 7, options)
    for job, ep in zip(jobs, episodes, strict=True):
        env = RobotSeatEnv(
            domain=dom, method=job.method, goal=job.goal, seed=7, trial=job.trial, options=options
        )
        total = _drive_robot_seat(env, ep, 7)
        got = env.session.episode()
        assert got.to_json() == ep.to_json(), job
        assert [(t.agent, t.step) for t in got.turns] == [(t.agent, t.step) for t in ep.turns]
        assert env.session.metrics() == episode_metrics(ep)
        assert total == -episode_metrics(ep)["extra_steps"]


@pytest.mark.parametrize("which", ["kitchen", "furniture"])
def test_collab_env_driven_with_both_seats_of_eval_is_the_eval_episode(which, request) -> None:
    dom = request.getfixturevalue(which)
    options = EvalOptions(ties=Ties.RANDOM)
    goals = (3, 5) if which == "kitchen" else (0, 1, 2)
    jobs = [
        Job(m, g, t) for m in ("cdp", "passive", "igm-best-leaf") for g in goals for t in (0, 1)
    ]
    episodes = run_here(dom.task, dom.bank, jobs, 5, options)
    for job, ep in zip(jobs, episodes, strict=True):
        env = CollabEnv(
            domain=dom, goal=job.goal, seed=5, method=job.method, trial=job.trial, options=options
        )
        env.reset(seed=5)
        total = 0.0
        for t in ep.turns:
            agent = "human" if t.agent == ep.human else "robot"
            assert env.agent_selection == agent
            obs, *_ = env.last()
            a = env.core.index[PASS if t.step is None else t.step]
            assert obs["action_mask"][a] == 1
            if agent == "robot":  # the method's own step is the one proposed
                assert env.infos["robot"]["proposal"] == a
            env.step(a)
            total += env.rewards["robot"]
        assert all(env.terminations.values())
        assert env.session.episode().to_json() == ep.to_json(), job
        assert total == -episode_metrics(ep)["extra_steps"]


def test_robot_seat_rewards_are_configurable(furniture) -> None:
    (ep,) = run_here(furniture.task, furniture.bank, [Job("passive", 1, 0)], 3, EvalOptions())
    env = RobotSeatEnv(
        domain=furniture, method="passive", goal=1, seed=3, extra_step_reward=-2.5, turn_reward=-0.1
    )
    total = _drive_robot_seat(env, ep, 3)
    m = episode_metrics(ep)
    # the human's first turn is not a step's reply: its turn cost is not charged
    assert total == pytest.approx(-2.5 * m["extra_steps"] - 0.1 * (len(ep.turns) - 1))


def test_seeker_seat_driven_with_eval_moves_is_the_eval_record(small) -> None:
    draws = ex.draw_episodes(small, 3, 3)
    records = ex.run_experiment(small, ex.METHODS, draws, 3, max_steps=40)
    for rec in records:
        env = SeekerSeatEnv(scenario=small, method=rec.method, trial=rec.draw.episode, max_steps=40)
        obs, info = env.reset(seed=3)
        seeker = rec.result.start[1]
        caught = truncated = False
        for f in rec.result.trace:
            if f.seeker_action is None:
                break
            a = MOVES.index(move_name(seeker.cell, f.seeker.cell))
            assert obs["action_mask"][a] == 1
            obs, r, caught, truncated, info = env.step(a)
            seeker = f.seeker
        assert caught == rec.result.caught and (caught or truncated)
        assert env.session.record() == rec
        assert ex.record_json(small, env.session.record()) == ex.record_json(small, rec)


# -- masked random rollouts ----------------------------------------------------------


def _check_collab_infos(env: CollabEnv) -> None:
    s, core = env.session, env.core
    tr = Tracker(core.task, core.bank)
    for agent, step in s.done:
        if step is not None:
            tr.apply(s.human if agent == "human" else s.robot, step)
    for info in env.infos.values():
        b = np.array([info["belief"][g] for g in core.bank.names])
        np.testing.assert_allclose(b, tr.belief, rtol=0, atol=1e-12)
        m = score(core.bank, tr.done, tr.belief, "tv", History.CONDITIONED)
        assert info["M"] == pytest.approx(m, abs=1e-12)
        assert info["turn"] == len(s.done)


def test_masked_random_rollout_of_1000_steps(kitchen) -> None:
    env = CollabEnv(domain=kitchen, goal="random")
    rng = np.random.default_rng(0)
    env.reset(seed=11)
    steps = episodes = 0
    total = 0.0
    while steps < 1000:
        agent = env.agent_selection
        obs, r, term, trunc, info = env.last()
        assert env.observation_space(agent).contains(obs)
        if term or trunc:
            if not env.agents or all(env.terminations[a] or env.truncations[a] for a in env.agents):
                if all(env.terminations.values()):
                    assert env.session.play.complete
                    assert total == -env.session.metrics()["extra_steps"]
                episodes += 1
                env.reset()
                total = 0.0
                continue
            env.step(None)
            continue
        s = env.session
        mask = obs["action_mask"]
        legal = {env.core.index[x] for x in s.legal(agent)}
        if agent == "robot":
            legal.add(len(env.core.actions) - 1)
        assert set(np.flatnonzero(mask)) == legal
        other = "robot" if agent == "human" else "human"
        assert not env.observe(other)["action_mask"].any()
        env.step(int(rng.choice(np.flatnonzero(mask))))
        total += env.rewards["robot"]
        assert env.rewards["robot"] == env.rewards["human"]
        if steps % 50 == 0:
            _check_collab_infos(env)
        steps += 1
    assert episodes >= 3


def test_masked_random_rollout_hide_seek(small) -> None:
    env = HideSeekEnv(scenario=small, max_steps=25)
    rng = np.random.default_rng(1)
    env.reset(seed=2)
    steps = 0
    while steps < 1000:
        obs, r, term, trunc, info = env.last()
        if term or trunc:
            if all(env.terminations[a] or env.truncations[a] for a in env.agents):
                env.reset()
                continue
            env.step(None)
            continue
        agent = env.agent_selection
        s = env.session
        mask = obs["action_mask"]
        assert {MOVES[i] for i in np.flatnonzero(mask)} == set(s.legal(agent))
        if agent == "hider":
            _check_hider_view(env, obs["observation"])
        env.step(int(rng.choice(np.flatnonzero(mask))))
        steps += 1


def _check_hider_view(env: HideSeekEnv, bits: np.ndarray) -> None:
    """The hider's observation holds exactly ``hider_view``: visible cells, its cell,
    the seeker only when in view, its heading."""
    view = env.session.hider_view()
    core = env.core
    p, cols = core.plane, core.cols
    visible = {(i // cols, i % cols) for i in np.flatnonzero(bits[p : 2 * p])}
    assert visible == {tuple(c) for c in view["visible"]}
    me = [(i // cols, i % cols) for i in np.flatnonzero(bits[2 * p : 3 * p])]
    assert me == [(view["hider"]["row"], view["hider"]["col"])]
    other = [(i // cols, i % cols) for i in np.flatnonzero(bits[3 * p : 4 * p])]
    want = [] if view["seeker"] is None else [(view["seeker"]["row"], view["seeker"]["col"])]
    assert other == want
    heading = int(np.flatnonzero(bits[4 * p : 4 * p + 8])[0])
    assert MOVES[heading] == view["hider"]["heading"]


# -- registration, refusals, the lazy import -----------------------------------------


def test_registered_ids_take_any_domain_folder() -> None:
    env = gymnasium.make("cdp/Collab-v0", domain_dir=str(ROOT / "domains/furniture"), goal=0)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs) and info["goal"] == "Chair"
    env = gymnasium.make("cdp/HideSeek-v0", map_dir=str(MAP), max_steps=10)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert set(info["belief"]) == set(load_scenario(MAP).names)


def test_bad_arguments_are_refused_in_one_line(furniture, small, tmp_path) -> None:
    with pytest.raises(CdpInputError, match="unknown goal"):
        CollabEnv(domain=furniture, goal="Sofa")
    with pytest.raises(CdpInputError, match="domain folder"):
        CollabEnv(tmp_path / "nope")
    env = CollabEnv(domain=furniture, goal=0)
    env.reset(seed=0)
    before = (env.agent_selection, env.observe("human")["observation"].tobytes(), env.session.done)
    with pytest.raises(CdpInputError, match="cannot pass"):
        env.step(len(env.core.actions) - 1)  # the human cannot pass
    with pytest.raises(CdpInputError, match="expected an action"):
        env.step(10_000)
    done_steps = np.flatnonzero(env.observe("human")["action_mask"] == 0)
    with pytest.raises(CdpInputError, match="not legal"):
        env.step(int(done_steps[0]))
    after = (env.agent_selection, env.observe("human")["observation"].tobytes(), env.session.done)
    assert after == before
    hs = HideSeekEnv(scenario=small)
    hs.reset(seed=0)
    hs.step(MOVES.index("stay"))  # the hider stays: the seeker's turn
    with pytest.raises(CdpInputError):
        hs.step(int(np.flatnonzero(hs.observe("seeker")["action_mask"] == 0)[0]))
    assert hs.agent_selection == "seeker" and hs.session.done == [("hider", "stay")]


def test_import_is_lazy_and_a_missing_extra_names_it() -> None:
    code = (
        "import sys, cdp_symbolic, cdp_symbolic.session;"
        "assert not any(m.split('.')[0] in ('gymnasium', 'pettingzoo') for m in sys.modules)"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
    code = (
        "import sys; sys.modules['pettingzoo'] = None\n"
        "try:\n import cdp_symbolic.envs\n"
        "except Exception as e: print(type(e).__name__, e)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], check=True, cwd=ROOT, capture_output=True, text=True
    ).stdout
    assert out.count("\n") == 1 and "'envs' extra" in out and "CdpError" in out


def test_masked_random_example_runs_and_reports_the_extra_steps() -> None:
    out = subprocess.run(
        [sys.executable, "examples/masked_random_agent.py", "--domain", "domains/furniture"],
        check=True,
        cwd=ROOT,
        capture_output=True,
        text=True,
    ).stdout.splitlines()
    last = out[-1]
    reward, extra = last.split("reward ")[1].split(", ")
    assert -int(reward) == int(extra.split()[0]) and len(out) > 5
