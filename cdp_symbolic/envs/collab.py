"""The collaborative game as a PettingZoo AEC env and a Gymnasium robot seat.

Both drive :class:`cdp_symbolic.session.CollabSession`, the one episode loop of
``cdp eval`` and ``cdp play``: the env adds spaces, masks and rewards, nothing else.

* actions: ``Discrete(n + 1)`` over the task's grounded steps (sorted, the same list for
  both agents) and a last index, ``pass``, that only the robot may take;
* observation: ``{"observation": int8 bits, "action_mask": int8}``; the bits are the
  done-set over the step vocabulary (``bank.vocab.steps``), then the state atoms
  (``task.atoms``);
* reward (shared): ``extra_step_reward`` per extra step (a step beyond the goal's own:
  the sum over an episode is ``-extra_steps`` of ``cdp eval``'s metrics at the default
  -1), plus ``turn_reward`` per turn;
* infos: the exact belief, M(s, H) (total variation over the live goals, as ``cdp
  belief`` and a session's proposal compute it) and the CDP flag, after every turn.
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
from cdp_symbolic.evaluation.options import EvalOptions  # noqa: E402
from cdp_symbolic.inference.cdp import History, score  # noqa: E402
from cdp_symbolic.inference.divergence import default_theta  # noqa: E402
from cdp_symbolic.session import CollabSession, Workbench  # noqa: E402
from cdp_symbolic.session.collab import DIVERGENCE  # noqa: E402

__all__ = ["PASS", "CollabCore", "CollabEnv", "RobotSeatEnv"]

PASS = "pass"
AGENTS = ("human", "robot")
RANDOM_GOAL = "random"


def _unpack(x: int, n: int) -> np.ndarray:
    """Bits ``0..n-1`` of ``x`` (bit 0 first) as int8."""
    raw = np.frombuffer(x.to_bytes((n + 7) // 8 or 1, "little"), np.uint8)
    return np.unpackbits(raw, count=n, bitorder="little").astype(np.int8)


class CollabCore:
    """What both collaborative envs share: the domain, the action list, the encoding
    of a session's state, and the reward's potential."""

    def __init__(
        self,
        domain_dir: str | Path | None,
        domain: Any,
        method: str,
        options: EvalOptions | None,
        extra_step_reward: float,
        turn_reward: float,
    ) -> None:
        self.domain = domain if domain is not None else load(domain_dir, "collab")
        self.task, self.bank = self.domain.task, self.domain.bank
        self.method = method
        self.options = options if options is not None else EvalOptions()
        self.extra_step_reward, self.turn_reward = float(extra_step_reward), float(turn_reward)
        self.steps: tuple[str, ...] = tuple(sorted({a.step for a in self.task.actions}))
        self.actions: tuple[str, ...] = (*self.steps, PASS)
        self.index = {s: i for i, s in enumerate(self.actions)}
        self.n_done, self.n_atoms = len(self.bank.vocab), len(self.task.atoms)
        self.obs_space = spaces.Box(0, 1, (self.n_done + self.n_atoms,), np.int8)
        self.mask_space = spaces.Box(0, 1, (len(self.actions),), np.int8)
        self.workbench: Workbench | None = None

    def goal_index(self, goal: str | int | None) -> int | None:
        if goal is None or goal == RANDOM_GOAL:
            return None
        if isinstance(goal, int) and not isinstance(goal, bool):
            if not 0 <= goal < len(self.bank):
                raise CdpInputError(
                    f"goal index {goal} outside 0..{len(self.bank) - 1}", param="goal"
                )
            return goal
        if goal not in self.bank.names:
            raise CdpInputError(
                f"unknown goal {goal!r}; expected one of {', '.join(self.bank.names)} "
                f"or {RANDOM_GOAL!r}",
                param="goal",
            )
        return self.bank.index(goal)

    def session(self, seed: int, goal: int | None, simulated: bool, trial: int) -> CollabSession:
        wb = self.workbench
        if wb is None or wb.seed != seed:
            wb = self.workbench = Workbench(self.task, self.bank, self.options, seed)
        return CollabSession(
            self.domain, self.method, self.options, seed, goal, simulated, trial, workbench=wb
        )

    def bits(self, s: CollabSession) -> np.ndarray:
        tr = s.play.ctx.tracker
        return np.concatenate((_unpack(tr.done, self.n_done), _unpack(tr.state, self.n_atoms)))

    def mask(self, s: CollabSession, agent: str) -> np.ndarray:
        m = np.zeros(len(self.actions), np.int8)
        if s.finished or s.turn != agent:
            return m
        for step in s.legal(agent):
            m[self.index[step]] = 1
        if agent == "robot":
            m[-1] = 1
        return m

    def potential(self, s: CollabSession) -> int:
        """Extra steps so far: steps done minus the target goal's steps among them; once
        the goal is complete, minus its realized length (the steps of the branch the
        episode completed), so that an episode's rewards sum to ``extra_steps`` of
        ``cdp eval``'s metrics (a step of a choice's alternative that the episode does
        not finish is charged at the end)."""
        play = s.play
        taken = sum(1 for _, _, step, *_ in play.raw if step is not None)
        target = play.target()
        if target is None:
            return taken
        g, done = self.bank.goals[target], play.ctx.tracker.done
        if g.is_complete(done):
            return taken - g.realized_length(done)
        return taken - (done & g.mask).bit_count()

    def info(self, s: CollabSession) -> dict[str, Any]:
        tr = s.play.ctx.tracker
        b = tr.belief
        m = float(score(self.bank, tr.done, b, DIVERGENCE, History.CONDITIONED))
        theta = default_theta(DIVERGENCE, int((b > 0).sum()))
        return {
            "belief": s.belief(),
            "M": m,
            "is_cdp": bool(m > theta),
            "turn": len(s.play.raw),
            "complete": bool(s.play.complete),
        }

    def proposal(self, s: CollabSession) -> int:
        """The method's step for the robot's turn, as an action. The decision is the one
        the session applies when the robot moves (``Play.decide`` draws it once per
        turn), so asking consumes no randomness; ``propose()``'s reasons are skipped
        (``CollabSession.proposed_step``)."""
        step = s.proposed_step()
        return self.index[step] if step is not None else len(self.actions) - 1

    def step_name(self, action: Any) -> str | None:
        a = int(action)
        if not 0 <= a < len(self.actions):
            raise CdpInputError(
                f"expected an action in 0..{len(self.actions) - 1}, found {a}", param="action"
            )
        name = self.actions[a]
        return None if name == PASS else name


class CollabEnv(AECEnv):
    """PettingZoo AEC env of the collaborative game: agents ``human`` and ``robot``, the
    human first.

    ``goal``: the human's goal (a name or bank index; its name is in the human's info),
    ``"random"`` (drawn per reset from the reset's seed), or None (unknown, as for a
    person: the episode ends when a goal the belief allows is complete). ``method``:
    the robot method the session consults; its proposal for the robot's turn is in the
    robot's info (``proposal``), and its draws keep the random streams those of ``cdp
    eval``. ``domain``: an already loaded domain instead of ``domain_dir``. ``trial``:
    the first episode's trial (``cdp eval``'s episode ``(seed, goal, trial)``); a reset
    without a seed moves to the next trial.
    """

    metadata = {"render_modes": ["ansi"], "name": "cdp_collab_v0", "is_parallelizable": False}

    def __init__(
        self,
        domain_dir: str | Path | None = None,
        goal: str | int | None = None,
        seed: int = 0,
        *,
        domain: Any = None,
        method: str = "passive",
        options: EvalOptions | None = None,
        extra_step_reward: float = -1.0,
        turn_reward: float = 0.0,
        trial: int = 0,
        render_mode: str | None = None,
    ) -> None:
        super().__init__()
        self.core = core = CollabCore(
            domain_dir, domain, method, options, extra_step_reward, turn_reward
        )
        self.goal_arg = goal
        core.goal_index(goal)  # refuse a bad goal now, not at reset
        self.seed, self.first_trial = int(seed), int(trial)
        self.trial = self.first_trial - 1
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise CdpInputError(f"unknown render_mode {render_mode!r}", param="render_mode")
        self.render_mode = render_mode
        self.possible_agents = list(AGENTS)
        space = spaces.Dict({"observation": core.obs_space, "action_mask": core.mask_space})
        self.observation_spaces = {a: space for a in AGENTS}
        self.action_spaces = {a: spaces.Discrete(len(core.actions)) for a in AGENTS}
        self.s: CollabSession | None = None

    def observation_space(self, agent: str) -> spaces.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self.action_spaces[agent]

    @property
    def session(self) -> CollabSession:
        if self.s is None:
            raise CdpInputError("call reset() before using the env")
        return self.s

    def reset(self, seed: int | None = None, options: dict | None = None) -> None:
        if seed is not None:
            self.seed, self.trial = int(seed), self.first_trial
        else:
            self.trial += 1
        core = self.core
        gi = core.goal_index(self.goal_arg)
        if self.goal_arg == RANDOM_GOAL:
            rng = np.random.default_rng(np.random.SeedSequence([self.seed, self.trial, 0xC0A1]))
            gi = int(rng.integers(len(core.bank)))
        self.goal = gi
        self.s = core.session(self.seed, gi, False, self.trial)
        self.agents = list(AGENTS)
        self.rewards = {a: 0.0 for a in AGENTS}
        self._cumulative_rewards = {a: 0.0 for a in AGENTS}
        self.terminations = {a: False for a in AGENTS}
        self.truncations = {a: False for a in AGENTS}
        self._potential = core.potential(self.s)
        self._set_infos()
        self.agent_selection = self.s.turn

    def _set_infos(self) -> None:
        s, core = self.session, self.core
        base = core.info(s)
        self.infos = {a: dict(base) for a in AGENTS}
        if self.goal is not None:
            self.infos["human"]["goal"] = core.bank.names[self.goal]
        if not s.finished and s.turn == "robot" and not self._stuck():
            self.infos["robot"]["proposal"] = core.proposal(s)

    def _stuck(self) -> bool:
        # the session's own bound on turns (Play.limit): only a loop that never finishes
        # the goal reaches it; the env truncates there
        return len(self.session.play.raw) >= self.session.play.limit

    def observe(self, agent: str) -> dict[str, np.ndarray]:
        s = self.session
        return {"observation": self.core.bits(s), "action_mask": self.core.mask(s, agent)}

    def step(self, action: Any) -> None:
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        s, core = self.session, self.core
        s.observe(agent, core.step_name(action))  # a refused action changes nothing
        self._cumulative_rewards[agent] = 0.0
        pot = core.potential(s)
        r = core.extra_step_reward * (pot - self._potential) + core.turn_reward
        self._potential = pot
        self.rewards = {a: r for a in AGENTS}
        if s.finished or self._stuck():
            done = bool(s.play.complete)
            self.terminations = {a: done for a in AGENTS}
            self.truncations = {a: not done for a in AGENTS}
        self._set_infos()
        self.agent_selection = s.turn
        self._accumulate_rewards()

    def render(self) -> str | None:
        if self.render_mode is None:
            return None
        s = self.session
        lines = [f"{a}: {st if st is not None else PASS}" for a, st in s.done]
        b = s.belief()
        best = max(b, key=lambda g: b[g]) if b else ""
        lines.append(f"next: {s.turn}; most likely goal: {best} ({b.get(best, 0.0):.2f})")
        return "\n".join(lines)

    def close(self) -> None:
        pass


class RobotSeatEnv(gymnasium.Env):
    """The robot's seat as a Gymnasium env; the human is the toolkit's simulated human
    (``cdp eval``'s draws: ``options.epsilon`` for noise, ``switch_prob`` / ``switch_at``
    / ``max_switches`` for a human who changes goal). Each ``step`` is the robot's turn
    then the human's reply. ``goal``: a name or index, or None / ``"random"`` (drawn per
    reset from the reset's seed). ``trial``: the first episode's trial number (``cdp
    eval``'s episode ``(seed, goal, trial)``); a reset without a seed moves to the next
    trial. Observation, action and reward as :class:`CollabEnv`'s; a masked-out action
    (a sampler that ignores the mask) is a pass that adds ``illegal_reward``, with
    ``info["illegal"]`` set."""

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(
        self,
        domain_dir: str | Path | None = None,
        goal: str | int | None = None,
        seed: int = 0,
        *,
        domain: Any = None,
        method: str = "passive",
        options: EvalOptions | None = None,
        extra_step_reward: float = -1.0,
        turn_reward: float = 0.0,
        trial: int = 0,
        illegal_reward: float = -1.0,
        render_mode: str | None = None,
    ) -> None:
        self.core = core = CollabCore(
            domain_dir, domain, method, options, extra_step_reward, turn_reward
        )
        self.goal_arg = goal
        self.illegal_reward = float(illegal_reward)
        core.goal_index(goal)
        self.base_seed, self.first_trial = int(seed), int(trial)
        self.episode_seed, self.trial = self.base_seed, self.first_trial - 1
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise CdpInputError(f"unknown render_mode {render_mode!r}", param="render_mode")
        self.render_mode = render_mode
        self.observation_space = spaces.Dict(
            {"observation": core.obs_space, "action_mask": core.mask_space}
        )
        self.action_space = spaces.Discrete(len(core.actions))
        self.s: CollabSession | None = None

    @property
    def session(self) -> CollabSession:
        if self.s is None:
            raise CdpInputError("call reset() before using the env")
        return self.s

    def _obs(self) -> dict[str, np.ndarray]:
        s = self.session
        return {"observation": self.core.bits(s), "action_mask": self.core.mask(s, "robot")}

    def _info(self) -> dict[str, Any]:
        s = self.session
        info = self.core.info(s)
        info["goal"] = self.core.bank.names[s.play.goal] if s.play.goal is not None else None
        if not s.finished:
            info["proposal"] = self.core.proposal(s)
        return info

    def reset(
        self, *, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            self.episode_seed, self.trial = int(seed), self.first_trial
        else:
            self.trial += 1
        core = self.core
        gi = core.goal_index(self.goal_arg)
        if gi is None:
            rng = np.random.default_rng(
                np.random.SeedSequence([self.episode_seed, self.trial, 0xC0A1])
            )
            gi = int(rng.integers(len(core.bank)))
        self.s = s = core.session(self.episode_seed, gi, True, self.trial)
        # the human moves first; its turn's reward comes with the robot's first step
        self._potential = core.potential(s)
        s.human_turn()
        return self._obs(), self._info()

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        s, core = self.session, self.core
        if s.finished:
            raise CdpInputError("the episode is over: call reset()")
        step = core.step_name(action)
        illegal = not core.mask(s, "robot")[int(action)]
        if illegal:  # a masked-out step: the robot passes, at a cost
            step = None
        s.observe("robot", step)
        turns = 1
        if not s.finished:
            s.human_turn()
            turns += 1
        pot = core.potential(s)
        r = core.extra_step_reward * (pot - self._potential) + core.turn_reward * turns
        r += self.illegal_reward if illegal else 0.0
        self._potential = pot
        info = self._info()
        info["illegal"] = illegal
        return self._obs(), float(r), bool(s.finished), False, info

    def render(self) -> str | None:
        if self.render_mode is None:
            return None
        return "\n".join(f"{a}: {st if st is not None else PASS}" for a, st in self.session.done)
