"""Hide-and-seek: Bayes filter over strategies, RHP tree, seekers and the episode loop."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.inference.belief import update
from cdp_symbolic.scenarios.hide_seek import Heading, Pose, build_world, ground_grid
from cdp_symbolic.scenarios.hide_seek.belief import (
    SightingFilter,
    live,
    move_likelihoods,
    top,
)
from cdp_symbolic.scenarios.hide_seek.episode import (
    CatchStats,
    IllegalMoveError,
    catch_time_stats,
    run_episode,
)
from cdp_symbolic.scenarios.hide_seek.game import (
    Observation,
    Scenario,
    default_spec_path,
    load_scenario,
    make_scenario,
)
from cdp_symbolic.scenarios.hide_seek.grid import Cell
from cdp_symbolic.scenarios.hide_seek.mapfile import parse_map
from cdp_symbolic.scenarios.hide_seek.rhp import RhpConfig, plan
from cdp_symbolic.scenarios.hide_seek.seekers import SEEKERS, CdpSeeker, make_seeker
from cdp_symbolic.scenarios.hide_seek.strategies import Evasion, Strategy, StrategySpec

ROOT = Path(__file__).resolve().parent.parent
DOMAIN = ROOT / "domains/hide_and_seek/domain.pddl"


def corridor(length: int = 7, theta: float = 99.0) -> Scenario:
    grid = parse_map("grid\n" + "." * length + "\n", "c.txt", default_name="corridor")
    world = build_world(grid, ground_grid(grid, DOMAIN))
    spec = StrategySpec(
        (Strategy("west", (), (0, 0)), Strategy("east", (), (0, length - 1))), Evasion(2), theta
    )
    return make_scenario(world, spec)


@pytest.fixture(scope="module")
def small() -> Scenario:
    return load_scenario(ROOT / "domains/hide_and_seek/small-dense-room")


# --- belief --------------------------------------------------------------------------


def test_core_filter_on_the_strategy_bank_is_bayes_rule() -> None:
    sc = corridor()
    bank, index = sc.bank, sc.bank.index
    assert len(bank) == 2 and bank.names == ("west", "east")
    prior = np.array([0.25, 0.75])
    # from (0,3) "west" steps to (0,2), "east" to (0,4)
    for dst, want in (((0, 2), [1.0, 0.0]), ((0, 4), [0.0, 1.0])):
        step = update(bank, prior, index[dst], index[(0, 3)])  # type: ignore[arg-type]
        assert step.belief.tolist() == want and not step.inconsistent
    eps = 0.1
    step = update(bank, prior, index[(0, 2)], index[(0, 3)], eps, 3)  # type: ignore[arg-type]
    lik = np.array([(1 - eps) + eps / 3, eps / 3])
    assert step.belief == pytest.approx(lik * prior / (lik * prior).sum(), abs=1e-15)
    # staying put is in neither strategy: all-zero likelihood keeps the belief, flagged
    stuck = update(bank, prior, index[(0, 3)], index[(0, 3)])  # type: ignore[arg-type]
    assert stuck.inconsistent and stuck.belief.tolist() == prior.tolist()
    assert np.isfinite(stuck.belief).all()
    assert live(np.array([0.5, 0.0, 0.01]), 0.05) == [0] and top(np.array([0.2, 0.8])) == [1]


def test_move_likelihoods_are_distributions() -> None:
    sc = corridor()
    for src in sc.world.grid.free:
        totals = np.zeros(2)
        for dst in sc.world.moves(src):
            totals += move_likelihoods(sc.bank, sc.world, src, dst, 0.1)
        assert totals == pytest.approx([1.0, 1.0])


def test_sighting_filter_updates_on_consecutive_sightings_only() -> None:
    sc = corridor()
    f = SightingFilter(sc, epsilon=0.0)
    seeker = Pose((0, 0), Heading.E)
    f.observe(Observation(1, seeker, Pose((0, 3), Heading.E)))
    assert f.updates == 0
    f.observe(Observation(2, seeker, Pose((0, 4), Heading.E)))
    assert f.belief.tolist() == pytest.approx([0.0, 1.0]) and f.updates == 1
    f.observe(Observation(3, seeker, None))
    f.observe(Observation(4, seeker, Pose((0, 5), Heading.E)))
    assert f.updates == 1  # a gap: no move was observed


def test_sighting_filter_skips_evasive_moves() -> None:
    sc = corridor()
    f = SightingFilter(sc, epsilon=0.0)
    seeker = Pose((0, 0), Heading.E)
    f.observe(Observation(1, seeker, Pose((0, 3), Heading.W)))  # the hider sees the seeker
    f.observe(Observation(2, seeker, Pose((0, 4), Heading.E)))
    f.observe(Observation(3, seeker, Pose((0, 5), Heading.E)))
    assert f.updates == 0 and f.belief.tolist() == [0.5, 0.5]
    f.observe(Observation(4, seeker, Pose((0, 6), Heading.E)))
    assert f.updates == 1 and top(f.belief) == [1]


def test_sighting_filter_flags_a_move_no_strategy_explains() -> None:
    sc = corridor()
    f = SightingFilter(sc, epsilon=0.0)
    seeker = Pose((0, 0), Heading.E)
    f.observe(Observation(1, seeker, Pose((0, 3), Heading.E)))
    f.observe(Observation(2, seeker, Pose((0, 3), Heading.E)))  # stayed: off both routes
    assert f.updates == 1 and f.inconsistent == 1 and f.belief.tolist() == [0.5, 0.5]


# --- RHP -----------------------------------------------------------------------------


def test_plan_captures_an_adjacent_hider() -> None:
    sc = corridor()
    p = plan(
        sc,
        Pose((0, 2), Heading.E),
        Pose((0, 3), Heading.E),
        np.array([0.5, 0.5]),
        np.random.default_rng(0),
    )
    assert p.path[0] == (0, 3) and p.captures and p.cost == 0.0


def test_plan_cost_is_distance_over_belief_at_depth_one() -> None:
    sc = corridor()
    belief = np.array([0.2, 0.8])
    p = plan(
        sc,
        Pose((0, 0), Heading.W),
        Pose((0, 5), Heading.E),
        belief,
        np.random.default_rng(0),
        RhpConfig(depth=1),
    )
    # under "east" (b = 0.8) the hider steps to (0, 6); the seeker gets to (0, 1)
    assert p.path == ((0, 1),) and p.strategy == 1
    assert p.cost == pytest.approx(5.0 / 0.8)


def test_plan_adds_the_cdp_distance() -> None:
    base = corridor()
    sc = Scenario(base.world, base.spec, base.policies, base.m_values, frozenset({(0, 3)}))
    args = (
        Pose((0, 0), Heading.W),
        Pose((0, 5), Heading.E),
        np.array([0.0, 1.0]),
        np.random.default_rng(0),
        RhpConfig(depth=1, radius=4.0),
    )
    # the hider steps to (0, 6): C_task = 5 from (0, 1), C_CDP = 3 to the CDP at (0, 3)
    assert plan(sc, *args).cost == pytest.approx(8.0)
    assert plan(sc, *args, use_cdp=False).cost == pytest.approx(5.0)
    far = Scenario(base.world, base.spec, base.policies, base.m_values, frozenset({(0, 0)}))
    assert plan(far, *args).cost == pytest.approx(5.0)  # outside the radius: no CDP term


# --- seekers and episodes ------------------------------------------------------------


class Still:
    name = "still"

    def reset(self, start: Pose) -> None:
        pass

    def choose(self, observation: Observation, rng: np.random.Generator) -> Cell:
        return observation.seeker.cell


class Jumper(Still):
    name = "jumper"

    def choose(self, observation: Observation, rng: np.random.Generator) -> Cell:
        return (observation.seeker.cell[0], observation.seeker.cell[1] + 3)


def test_hider_walking_into_an_unseen_seeker_is_caught() -> None:
    sc = corridor(3)
    starts = (Pose((0, 0), Heading.W), Pose((0, 1), Heading.E))
    res = run_episode(sc, Still(), np.random.default_rng(0), strategy=1, starts=starts)
    assert res.caught and res.steps == 1 and res.trace[-1].hider.cell == (0, 1)
    assert res.trace[-1].hider_action == "(move c00_00 c00_01 hider)"
    assert res.trace[-1].seeker_action is None  # caught before the seeker's turn


def test_uncaught_episode_is_capped() -> None:
    sc = corridor(7)
    starts = (Pose((0, 5), Heading.E), Pose((0, 0), Heading.W))
    res = run_episode(
        sc, Still(), np.random.default_rng(0), max_steps=12, strategy=1, starts=starts
    )
    assert not res.caught and res.steps == 12 and len(res.trace) == 12
    assert {f.seeker_action for f in res.trace} == {"(stay c00_00 seeker)"}


def test_illegal_seeker_move_raises() -> None:
    sc = corridor(7)
    starts = (Pose((0, 6), Heading.E), Pose((0, 0), Heading.W))
    with pytest.raises(IllegalMoveError):
        run_episode(sc, Jumper(), np.random.default_rng(0), strategy=1, starts=starts)


@pytest.mark.parametrize("name", sorted(SEEKERS))
def test_every_seeker_plays_reproducibly(small: Scenario, name: str) -> None:
    runs = []
    for _ in range(2):
        rng = np.random.default_rng(7)
        runs.append([run_episode(small, make_seeker(name, small), rng) for _ in range(3)])
    assert runs[0] == runs[1]
    for res in runs[0]:
        assert 1 <= res.steps <= 100 and len(res.trace) == res.steps
        assert res.caught == (res.trace[-1].hider.cell == res.trace[-1].seeker.cell)


def test_episode_trace_replays_on_the_pddl_state(small: Scenario) -> None:
    """Every move is an applicable ground action; replaying them gives the same cells."""
    res = run_episode(small, make_seeker("cdp", small), np.random.default_rng(11))
    gt = small.world.pddl
    task = gt.task
    state = gt.state(res.start[0].cell, res.start[1].cell)
    for frame in res.trace:
        for name in (frame.hider_action, frame.seeker_action):
            if name is None:
                continue
            index = task.action_index(name)
            assert index is not None and task.actions[index].applicable(state)
            state = task.successor(state, index)
        assert gt.cell_of(state, "hider") == frame.hider.cell
        assert gt.cell_of(state, "seeker") == frame.seeker.cell
        assert frame.belief is not None and sum(frame.belief) == pytest.approx(1.0)


def test_cdp_seeker_follows_its_queue_after_losing_sight(small: Scenario) -> None:
    seeker = CdpSeeker(small)
    rng = np.random.default_rng(3)
    me = Pose((7, 4), Heading.N)
    first = seeker.choose(Observation(1, me, Pose((3, 4), Heading.S)), rng)
    queue = list(seeker.queue)
    assert first in small.world.moves(me.cell) and queue
    nxt = seeker.choose(Observation(2, Pose(first, Heading.N), None), rng)
    assert nxt == queue[0]


def test_make_seeker_rejects_unknown_names(small: Scenario) -> None:
    with pytest.raises(CdpInputError):
        make_seeker("oracle", small)


def test_catch_time_stats_and_spec_path() -> None:
    class R:
        def __init__(self, steps: int, caught: bool = True) -> None:
            self.steps, self.caught = steps, caught

    stats = catch_time_stats([R(10), R(20), R(30, False)])  # type: ignore[list-item]
    assert stats.mean == 20 and stats.se == pytest.approx(10 / math.sqrt(3))
    assert (stats.n, stats.caught) == (3, 2)
    assert catch_time_stats([]) == CatchStats(0.0, 0.0, 0, 0)  # never NaN
    assert catch_time_stats([R(7)]) == CatchStats(7.0, 0.0, 1, 1)  # type: ignore[list-item]
    assert default_spec_path(ROOT / "domains/hide_and_seek/crossroad") == (
        ROOT / "htn_specs/hide_and_seek/crossroad.yaml"
    )
