"""A live (or simulated) hide-and-seek session: a person is the hider (issue 21).

:class:`HideSeekSession` wraps :class:`cdp_symbolic.scenarios.hide_seek.episode.Chase`,
the loop ``cdp eval`` and ``cdp play`` drive on a map. The seeker is a method
(``cdp``, ``random-explore``, ``min-distance``); the hider is a person who sees only
:meth:`HideSeekSession.hider_view`, or the simulated hider of ``cdp eval``. Moves are
compass names (``N``, ``NE``, ... ``NW``) or ``stay``.

Episode ``trial`` of ``seed`` has ``cdp eval``'s draws: the strategy and both start
poses of ``experiment.draw_episodes``, and the generator ``default_rng([seed,
trial])``. The simulated hider draws from that generator between the seeker's draws,
so a person's session (who draws nothing) sees other seeker draws than the simulated
episode does; both are exact and resume exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from cdp_symbolic.errors import CdpInputError, suggest
from cdp_symbolic.scenarios.hide_seek.belief import top
from cdp_symbolic.scenarios.hide_seek.episode import MAX_STEPS, Chase, EpisodeResult
from cdp_symbolic.scenarios.hide_seek.experiment import Draw, Record, draw_episodes
from cdp_symbolic.scenarios.hide_seek.game import Scenario
from cdp_symbolic.scenarios.hide_seek.grid import Cell, GridMap, Heading
from cdp_symbolic.scenarios.hide_seek.seekers import SEEKERS, make_seeker
from cdp_symbolic.scenarios.hide_seek.world import Pose
from cdp_symbolic.session.collab import IllegalMove, Proposal

__all__ = ["STAY", "HideSeekSession", "move_name"]

STAY = "stay"
AGENTS = ("hider", "seeker")


def move_name(src: Cell, dst: Cell) -> str:
    """``N`` ... ``NW`` for a one-cell move, ``stay`` for none."""
    h = Heading.of_move(src, dst)
    return STAY if h is None else h.name


def _pose(pose: Pose) -> dict[str, Any]:
    return {
        "cell": GridMap.cell_name(pose.cell),
        "row": pose.cell[0],
        "col": pose.cell[1],
        "heading": pose.heading.name,
    }


class HideSeekSession:
    """One hide-and-seek episode, time step by time step: the hider moves, then the
    seeker. ``goal``: the simulated hider's strategy (a name or index; default: the
    episode's drawn strategy); a person's session has none."""

    def __init__(
        self,
        scenario: Scenario,
        method: str = "cdp",
        options: Any = None,
        seed: int = 0,
        goal: str | int | None = None,
        simulated_human: bool = False,
        trial: int = 0,
        *,
        max_steps: int = MAX_STEPS,
        draw: Draw | None = None,
    ) -> None:
        if method not in SEEKERS:
            raise CdpInputError(
                f"unknown seeker {method!r}",
                param="method",
                hint=suggest(method, list(SEEKERS)) or "choose one of " + ", ".join(SEEKERS),
            )
        if trial < 0:
            raise CdpInputError(f"expected trial >= 0, found {trial}", param="trial")
        self.scenario, self.method, self.seed, self.trial = scenario, method, seed, trial
        self.simulated_human = simulated_human
        self.draw = draw if draw is not None else draw_episodes(scenario, trial + 1, seed)[trial]
        strategy: int | None = self.draw.strategy if simulated_human else None
        if goal is not None:
            names = list(scenario.names)
            if isinstance(goal, int) and not isinstance(goal, bool):
                if not 0 <= goal < len(names):
                    raise CdpInputError(f"strategy index {goal} outside 0..{len(names) - 1}")
                strategy = goal
            elif goal in names:
                strategy = names.index(goal)
            else:
                raise CdpInputError(
                    f"unknown hider strategy {goal!r}", param="goal", hint=suggest(str(goal), names)
                )
            if not simulated_human:
                strategy = None  # a person follows no strategy of the bank
        self.goal = goal
        rng = np.random.default_rng([seed, self.draw.episode])
        self.chase = Chase(
            scenario,
            make_seeker(method, scenario),
            rng,
            max_steps,
            strategy,
            self.draw.starts,
            simulated_hider=simulated_human,
        )
        self._turns: list[tuple[str, str]] = []
        self._proposal: Proposal | None = None

    @property
    def turn(self) -> str:
        return "hider" if self.chase.hider_next else "seeker"

    @property
    def finished(self) -> bool:
        return self.chase.finished

    @property
    def done(self) -> list[tuple[str, str]]:
        return list(self._turns)

    def _moves(self, agent: str) -> dict[str, Cell]:
        if agent not in AGENTS:
            raise IllegalMove(f"unknown agent {agent!r}; expected 'hider' or 'seeker'")
        c = self.chase
        here = c.hider.cell if agent == "hider" else c.seeker_pose.cell
        return {move_name(here, dst): dst for dst in c.world.moves(here)}

    def legal(self, agent: str) -> list[str]:
        """The moves ``agent`` may make from where it stands, sorted."""
        return sorted(self._moves(agent))

    def observe(self, agent: str, step: str) -> None:
        """Apply ``agent``'s move. The hider's: a person's move (refused for a simulated
        hider). The seeker's: an outside agent's move (an RL policy in
        :mod:`cdp_symbolic.envs`); the seeker's method still decides first, as
        :meth:`propose` does, so its belief and random draws advance exactly as in
        ``cdp eval``, then the given move replaces the decided one. Refused (nothing
        changes) for an unknown or illegal move, the other agent's turn or a finished
        session. A session whose seeker was moved so replays with :meth:`resume` only
        where the given moves were the method's."""
        moves = self._moves(agent)
        if self.finished:
            raise IllegalMove("the session is finished")
        if agent != self.turn:
            raise IllegalMove(f"it is the {self.turn}'s turn, not the {agent}'s")
        if agent == "hider" and self.simulated_human:
            raise IllegalMove("this session's hider is simulated: its moves are drawn")
        key = step.strip() if isinstance(step, str) else step
        if isinstance(key, str) and key.lower() == STAY:
            key = STAY
        elif isinstance(key, str):
            key = key.upper()
        if key not in moves:
            known = [h.name for h in Heading] + [STAY]
            if key not in known:
                raise IllegalMove(
                    f"unknown move {step!r}; expected one of {', '.join(known)}",
                    hint=suggest(str(step), known),
                )
            raise IllegalMove(f"move {key} is not legal for the {agent} here (a wall or the edge)")
        if agent == "seeker":
            self.propose()  # the method's decision: its belief and draws advance
            self.chase.pending = moves[key]
            self.chase.apply_seeker()
            self._turns.append(("seeker", key))
        else:
            self.chase.apply_hider(moves[key])
            self._turns.append(("hider", key))
        self._proposal = None

    def human_turn(self) -> str:
        """A simulated hider's move: drawn as ``cdp eval`` draws it, then applied."""
        if not self.simulated_human:
            raise IllegalMove("this session's hider is not simulated")
        if self.finished:
            raise IllegalMove("the session is finished")
        if self.turn != "hider":
            raise IllegalMove("it is the seeker's turn, not the hider's")
        c = self.chase
        src = c.hider.cell
        dst = c.hider_draw()
        c.apply_hider(dst)
        name = move_name(src, dst)
        self._turns.append(("hider", name))
        self._proposal = None
        return name

    def propose(self) -> Proposal:
        """The seeker's move now (decided once; applies nothing)."""
        if self.finished:
            raise IllegalMove("the session is finished")
        if self.turn != "seeker":
            raise IllegalMove("it is the hider's turn, not the seeker's")
        if self._proposal is None:
            c = self.chase
            dst = c.seeker_decide()
            step = move_name(c.seeker_pose.cell, dst)
            sees = c.observation is not None and c.observation.hider is not None
            m = float(self.scenario.m_values.get(dst, 0.0))
            is_cdp = dst in self.scenario.cdp_cells
            why = (
                f"The seeker ({self.method}) moves {step}: "
                + ("it can see you" if sees else "it cannot see you")
                + ("; that cell tells strategies apart" if is_cdp else "")
                + "."
            )
            self._proposal = Proposal(
                step, why, self._belief_top(), m, is_cdp, {"sees_hider": float(sees)}, None
            )
        return self._proposal

    def robot_turn(self) -> Proposal:
        """:meth:`propose`, then the seeker moves."""
        p = self.propose()
        self.chase.apply_seeker()
        assert p.step is not None
        self._turns.append(("seeker", p.step))
        self._proposal = None
        return p

    def _belief_top(self) -> tuple[tuple[str, float], ...]:
        b = getattr(self.chase.seeker, "belief", None)
        if b is None:
            return ()
        names = self.scenario.names
        return tuple((names[i], float(b[i])) for i in top(np.asarray(b), 3))

    def belief(self) -> dict[str, float]:
        """The seeker's posterior over the hider's strategies."""
        b = getattr(self.chase.seeker, "belief", None)
        return {} if b is None else {n: float(b[i]) for i, n in enumerate(self.scenario.names)}

    def hider_view(self) -> dict[str, Any]:
        """What the hider sees (JSON-able): its own pose, the free cells in its field of
        view, the seeker only if it is in view, the legal moves; nothing else."""
        c = self.chase
        vis = c.world.vis
        seen = vis.visible(c.hider.cell, c.hider.pose.heading)
        grid = c.world.grid
        seeker = (
            _pose(c.seeker_pose)
            if c.seeker_pose.cell in seen or c.seeker_pose.cell == c.hider.cell
            else None
        )
        return {
            "rows": grid.rows,
            "cols": grid.cols,
            "t": c.t,
            "max_steps": c.max_steps,
            "hider": _pose(c.hider.pose),
            "visible": sorted([r, col] for r, col in seen),
            "seeker": seeker,
            "legal": self.legal("hider") if not self.finished and self.turn == "hider" else [],
            "finished": self.finished,
            "caught": c.caught,
        }

    def result(self) -> EpisodeResult:
        return self.chase.result()

    def record(self) -> Record:
        """The episode as ``cdp eval``'s record (``experiment.record_json`` writes it)."""
        return Record(self.method, self.draw, self.chase.result())

    def metrics(self) -> dict[str, Any]:
        """``cdp eval``'s per-episode numbers: caught, time to catch (the cap when not
        caught), sightings."""
        r = self.chase.result()
        return {"caught": r.caught, "steps": r.steps, "sightings": r.sightings}

    @classmethod
    def resume(
        cls,
        scenario: Scenario,
        method: str,
        options: Any,
        seed: int,
        goal: str | int | None,
        turns: Sequence[tuple[str, str]],
        simulated_human: bool = False,
        trial: int = 0,
        **kwargs: Any,
    ) -> HideSeekSession:
        """The session after the stored ``turns``, exactly: the seeker decides again
        (its random draws advance as they did) and must repeat each stored move; a
        simulated hider's moves are drawn again and must match."""
        s = cls(scenario, method, options, seed, goal, simulated_human, trial, **kwargs)
        for k, (agent, step) in enumerate(turns, start=1):
            if agent != s.turn or s.finished:
                raise IllegalMove(f"stored turn {k} ({agent}:{step}) is out of turn")
            if agent == "seeker":
                got = s.robot_turn().step
            elif simulated_human:
                got = s.human_turn()
            else:
                s.observe("hider", step)
                continue
            if got != step:
                raise IllegalMove(f"stored turn {k} ({agent}:{step}) does not replay: {got}")
        return s
