"""Hide-and-seek as a PettingZoo AEC env and a Gymnasium seeker seat.

Both drive :class:`cdp_symbolic.session.HideSeekSession`, the loop of ``cdp eval`` on a
map. Each time step is the hider's move, then the seeker's (none when the hider steps
onto the seeker).

* actions: ``Discrete(9)``: ``N NE E SE S SW W NW stay`` (:data:`MOVES`), masked to the
  moves legal from the agent's cell;
* observation: ``{"observation": int8 bits, "action_mask": int8}``; the bits are four
  ``rows x cols`` planes, flattened row-major: the map's free cells, the cells in the
  agent's field of view, its own cell, the other agent's cell only when in view
  (the hider's view is exactly ``HideSeekSession.hider_view``), then 8 bits of its
  heading (one-hot) and 1 bit "it is my turn";
* reward: the seeker ``catch_reward`` when it catches the hider (the hider its
  negative), ``time_reward`` to the seeker per time step;
* infos (the seeker's): the seeker method's belief over the hider's strategies, the
  CDP map's M at the seeker's cell and whether it is a CDP cell.

The seeker's move is the agent's; the seeker method (``method``) still decides at every
seeker turn, so its belief (in the infos) follows the episode and its random draws are
``cdp eval``'s (``HideSeekSession.observe("seeker", move)``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cdp_symbolic.envs._deps import require

gymnasium, pettingzoo = require()

from gymnasium import spaces  # noqa: E402
from pettingzoo import AECEnv  # noqa: E402

from cdp_symbolic.envs._load import load  # noqa: E402
from cdp_symbolic.errors import CdpInputError  # noqa: E402
from cdp_symbolic.scenarios.hide_seek.episode import MAX_STEPS  # noqa: E402
from cdp_symbolic.scenarios.hide_seek.grid import Heading  # noqa: E402
from cdp_symbolic.scenarios.hide_seek.world import Pose  # noqa: E402
from cdp_symbolic.session import HideSeekSession  # noqa: E402
from cdp_symbolic.session.hide_seek import STAY  # noqa: E402

__all__ = ["MOVES", "HideSeekEnv", "SeekerSeatEnv"]

MOVES: tuple[str, ...] = (*(h.name for h in Heading), STAY)
AGENTS = ("hider", "seeker")


class HideSeekCore:
    """The map, the encoding of each agent's view, and the seeker's forced move."""

    def __init__(
        self, map_dir: str | Path | None, scenario: Any, method: str, max_steps: int
    ) -> None:
        self.scenario = scenario if scenario is not None else load(map_dir, "hide-seek")
        if not 1 <= max_steps <= 10_000:
            raise CdpInputError(f"expected 1 <= max_steps <= 10000, found {max_steps}")
        self.method, self.max_steps = method, int(max_steps)
        world = self.scenario.world
        grid = world.grid
        self.rows, self.cols = grid.rows, grid.cols
        self.plane = self.rows * self.cols
        self.free = np.zeros(self.plane, np.int8)
        for r, c in grid.free:
            self.free[r * self.cols + c] = 1
        self.size = 4 * self.plane + len(Heading) + 1
        self.obs_space = spaces.Box(0, 1, (self.size,), np.int8)
        self.mask_space = spaces.Box(0, 1, (len(MOVES),), np.int8)
        self.index = {m: i for i, m in enumerate(MOVES)}

    def session(self, seed: int, goal: Any, simulated: bool, trial: int) -> HideSeekSession:
        return HideSeekSession(
            self.scenario,
            self.method,
            None,
            seed,
            goal,
            simulated,
            trial,
            max_steps=self.max_steps,
        )

    def poses(self, s: HideSeekSession, agent: str) -> tuple[Pose, Pose]:
        c = s.chase
        me, other = (c.hider.pose, c.seeker_pose)
        return (me, other) if agent == "hider" else (other, me)

    def bits(self, s: HideSeekSession, agent: str) -> np.ndarray:
        c = s.chase
        me, other = self.poses(s, agent)
        seen = c.world.vis.visible(me.cell, me.heading)
        out = np.zeros(self.size, np.int8)
        p, cols = self.plane, self.cols
        out[:p] = self.free
        for r, col in seen:
            out[p + r * cols + col] = 1
        out[2 * p + me.cell[0] * cols + me.cell[1]] = 1
        if other.cell in seen or other.cell == me.cell:
            out[3 * p + other.cell[0] * cols + other.cell[1]] = 1
        out[4 * p + int(me.heading)] = 1
        out[-1] = int(not s.finished and s.turn == agent)
        return out

    def mask(self, s: HideSeekSession, agent: str) -> np.ndarray:
        m = np.zeros(len(MOVES), np.int8)
        if s.finished or s.turn != agent:
            return m
        for mv in s.legal(agent):
            m[self.index[mv]] = 1
        return m

    def move(self, action: Any) -> str:
        a = int(action)
        if not 0 <= a < len(MOVES):
            raise CdpInputError(
                f"expected an action in 0..{len(MOVES) - 1}, found {a}", param="action"
            )
        return MOVES[a]

    def seeker_move(self, s: HideSeekSession, move: str) -> None:
        """The seeker's turn with the agent's ``move`` (``HideSeekSession.observe``: the
        method decides first, so its belief and draws advance as in ``cdp eval``, then
        the agent's move replaces the decided one)."""
        s.observe("seeker", move)

    def info(self, s: HideSeekSession) -> dict[str, Any]:
        cell = s.chase.seeker_pose.cell
        return {
            "belief": s.belief(),
            "M": float(self.scenario.m_values.get(cell, 0.0)),
            "is_cdp": bool(cell in self.scenario.cdp_cells),
            "t": s.chase.t,
            "caught": bool(s.chase.caught),
        }


class HideSeekEnv(AECEnv):
    """PettingZoo AEC env of hide-and-seek: agents ``hider`` (first) and ``seeker``,
    each observing its own partial view. ``method``: the seeker method consulted at
    every seeker turn (its belief is in the seeker's infos, its proposal as
    ``proposal``); ``trial``: the first episode's draw of ``cdp eval`` (start poses);
    a reset without a seed moves to the next trial."""

    metadata = {"render_modes": ["ansi"], "name": "cdp_hide_seek_v0", "is_parallelizable": False}

    def __init__(
        self,
        map_dir: str | Path | None = None,
        seed: int = 0,
        *,
        scenario: Any = None,
        method: str = "cdp",
        max_steps: int = MAX_STEPS,
        catch_reward: float = 1.0,
        time_reward: float = 0.0,
        trial: int = 0,
        render_mode: str | None = None,
    ) -> None:
        super().__init__()
        self.core = core = HideSeekCore(map_dir, scenario, method, max_steps)
        self.catch_reward, self.time_reward = float(catch_reward), float(time_reward)
        self.seed, self.first_trial, self.trial = int(seed), int(trial), int(trial) - 1
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise CdpInputError(f"unknown render_mode {render_mode!r}", param="render_mode")
        self.render_mode = render_mode
        self.possible_agents = list(AGENTS)
        space = spaces.Dict({"observation": core.obs_space, "action_mask": core.mask_space})
        self.observation_spaces = {a: space for a in AGENTS}
        self.action_spaces = {a: spaces.Discrete(len(MOVES)) for a in AGENTS}
        self.s: HideSeekSession | None = None

    def observation_space(self, agent: str) -> spaces.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self.action_spaces[agent]

    @property
    def session(self) -> HideSeekSession:
        if self.s is None:
            raise CdpInputError("call reset() before using the env")
        return self.s

    def reset(self, seed: int | None = None, options: dict | None = None) -> None:
        if seed is not None:
            self.seed, self.trial = int(seed), self.first_trial
        else:
            self.trial += 1
        self.s = self.core.session(self.seed, None, False, self.trial)
        self.agents = list(AGENTS)
        self.rewards = {a: 0.0 for a in AGENTS}
        self._cumulative_rewards = {a: 0.0 for a in AGENTS}
        self.terminations = {a: False for a in AGENTS}
        self.truncations = {a: False for a in AGENTS}
        self._set_infos()
        self.agent_selection = self.s.turn

    def _set_infos(self) -> None:
        s = self.session
        self.infos = {"hider": {"t": s.chase.t}, "seeker": self.core.info(s)}
        if not s.finished and s.turn == "seeker":
            p = s.propose()
            assert p.step is not None
            self.infos["seeker"]["proposal"] = self.core.index[p.step]

    def observe(self, agent: str) -> dict[str, np.ndarray]:
        s = self.session
        return {"observation": self.core.bits(s, agent), "action_mask": self.core.mask(s, agent)}

    def step(self, action: Any) -> None:
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        s, core = self.session, self.core
        move = core.move(action)
        if agent == "hider":  # a refused move changes nothing
            s.observe("hider", move)
        else:
            core.seeker_move(s, move)
        self._cumulative_rewards[agent] = 0.0
        r = 0.0
        if s.finished and s.chase.caught:
            r = self.catch_reward
        if agent == "seeker" or s.finished:
            r += self.time_reward
        self.rewards = {"seeker": r, "hider": -r}
        if s.finished:
            caught = bool(s.chase.caught)
            self.terminations = {a: caught for a in AGENTS}
            self.truncations = {a: not caught for a in AGENTS}
        self._set_infos()
        self.agent_selection = s.turn
        self._accumulate_rewards()

    def render(self) -> str | None:
        if self.render_mode is None:
            return None
        return render_grid(self.session)

    def close(self) -> None:
        pass


def render_grid(s: HideSeekSession) -> str:
    c = s.chase
    grid = c.world.grid
    rows = []
    for r in range(grid.rows):
        row = []
        for col in range(grid.cols):
            cell = (r, col)
            if cell == c.hider.cell:
                row.append("H")
            elif cell == c.seeker_pose.cell:
                row.append("S")
            elif cell in grid.blocked:
                row.append("#")
            else:
                row.append(".")
        rows.append("".join(row))
    return "\n".join(rows)


class SeekerSeatEnv(gymnasium.Env):
    """The seeker's seat as a Gymnasium env beside ``cdp eval``'s simulated hider
    (strategy ``goal``, default the episode's drawn one). Each ``step`` is the seeker's
    move, then the hider's next move. Reward: ``catch_reward`` on a catch plus
    ``time_reward`` per step; truncated after ``max_steps`` time steps. A masked-out
    move is ``stay`` and adds ``illegal_reward`` (``info["illegal"]``)."""

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(
        self,
        map_dir: str | Path | None = None,
        seed: int = 0,
        *,
        scenario: Any = None,
        method: str = "cdp",
        goal: str | int | None = None,
        max_steps: int = MAX_STEPS,
        catch_reward: float = 1.0,
        time_reward: float = 0.0,
        trial: int = 0,
        illegal_reward: float = -1.0,
        render_mode: str | None = None,
    ) -> None:
        self.core = core = HideSeekCore(map_dir, scenario, method, max_steps)
        self.goal = goal
        self.illegal_reward = float(illegal_reward)
        self.catch_reward, self.time_reward = float(catch_reward), float(time_reward)
        self.episode_seed, self.first_trial = int(seed), int(trial)
        self.trial = self.first_trial - 1
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise CdpInputError(f"unknown render_mode {render_mode!r}", param="render_mode")
        self.render_mode = render_mode
        self.observation_space = spaces.Dict(
            {"observation": core.obs_space, "action_mask": core.mask_space}
        )
        self.action_space = spaces.Discrete(len(MOVES))
        self.s: HideSeekSession | None = None

    @property
    def session(self) -> HideSeekSession:
        if self.s is None:
            raise CdpInputError("call reset() before using the env")
        return self.s

    def _obs(self) -> dict[str, np.ndarray]:
        s = self.session
        return {
            "observation": self.core.bits(s, "seeker"),
            "action_mask": self.core.mask(s, "seeker"),
        }

    def _advance(self) -> None:
        """Simulated hider moves until it is the seeker's turn or the episode is over
        (a hider that steps onto the seeker ends the time step at once)."""
        s = self.session
        while not s.finished and s.turn == "hider":
            s.human_turn()

    def reset(
        self, *, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            self.episode_seed, self.trial = int(seed), self.first_trial
        else:
            self.trial += 1
        self.s = self.core.session(self.episode_seed, self.goal, True, self.trial)
        self._advance()
        return self._obs(), self.core.info(self.session)

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        s = self.session
        if s.finished:
            raise CdpInputError("the episode is over: call reset()")
        move = self.core.move(action)
        illegal = not self.core.mask(s, "seeker")[int(action)]
        if illegal:  # a masked-out move: the seeker stays, at a cost
            move = STAY
        self.core.seeker_move(s, move)
        self._advance()
        caught = bool(s.chase.caught)
        r = self.time_reward + (self.catch_reward if caught else 0.0)
        r += self.illegal_reward if illegal else 0.0
        info = self.core.info(s)
        info["illegal"] = illegal
        return self._obs(), r, caught, bool(s.finished and not caught), info

    def render(self) -> str | None:
        return None if self.render_mode is None else render_grid(self.session)
