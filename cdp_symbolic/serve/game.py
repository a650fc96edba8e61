"""The server's one adapter over the Session API (cdp_symbolic.session).

Everything the server needs from a live episode goes through :class:`LiveGame`: the
person's seat (``"human"`` in the kitchen, ``"hider"`` in hide-and-seek) and the
robot's, the legal steps, the robot's reply with its why, the view the page draws, and
rebuilding a stored episode. A change of the Session API is a change here only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.serve.text import Aliases, load_aliases
from cdp_symbolic.serve.view import state_after, state_view

COLLAB, HIDESEEK = "collab", "hideseek"
SEATS = {COLLAB: ("human", "robot"), HIDESEEK: ("hider", "seeker")}
WORKBENCHES = 16
# hide-and-seek's moves (the Session API's names) and the words a person may type
MOVES = frozenset(["N", "NE", "E", "SE", "S", "SW", "W", "NW", "stay"])
_DIRECTIONS = {
    "N": ("north", "up"),
    "NE": ("north east", "northeast", "up right"),
    "E": ("east", "right"),
    "SE": ("south east", "southeast", "down right"),
    "S": ("south", "down"),
    "SW": ("south west", "southwest", "down left"),
    "W": ("west", "left"),
    "NW": ("north west", "northwest", "up left"),
}
COMPASS = Aliases(
    steps={
        **{
            m: tuple(f"{verb}{w}" for w in words for verb in ("", "go ", "move "))
            for m, words in _DIRECTIONS.items()
        },
        "stay": ("stay", "wait", "stay here", "hide", "stay put"),
    }
)


@dataclass(frozen=True, slots=True)
class RobotMove:
    """The robot's step (None: it passed), the Session's one-line why (it names the
    belief), a why that does not, and the robot's internals."""

    step: str | None
    why: str
    plain_why: str
    internals: dict[str, Any]

    def public(self, internals: bool) -> dict[str, Any]:
        return {"step": self.step, "why": self.why if internals else self.plain_why}


def plain_why(step: str | None, kind: str = "collab") -> str:
    """A why that shows neither the belief nor the robot's search."""
    if kind == HIDESEEK:
        return f"The seeker moves {step}."
    if step is None:
        return "I wait: none of my steps helps now."
    return f"I do {step}: of the steps I can take, it helps most with what you may be making."


@dataclass(frozen=True, slots=True, eq=False)
class Domain:
    """A domain loaded once for the server: its kind, the loaded object the Session
    API takes, the goals and methods a session may name, and the aliases."""

    kind: str
    name: str
    loaded: Any
    goals: tuple[str, ...]
    methods: tuple[str, ...]
    aliases: Aliases
    vocab: frozenset[str]
    # the Session API's shared search caches, one per (method options, seed): they
    # change only speed, never a decision (bounded by WORKBENCHES)
    workbenches: dict[Any, Any] = field(default_factory=dict)

    @property
    def seats(self) -> tuple[str, str]:
        return SEATS[self.kind]


def load_domain(domain_dir: str | Path, max_ground_actions: int | None = None) -> Domain:
    """Load a cooking domain (compiler.pipeline.load) or a hide-and-seek map folder."""
    from cdp_symbolic.scenarios.registry import detect

    entry = detect(domain_dir)
    if entry.name == "hide-and-seek":
        from cdp_symbolic.scenarios.hide_seek.game import load_scenario
        from cdp_symbolic.scenarios.hide_seek.seekers import SEEKERS

        kw = {} if max_ground_actions is None else {"max_ground_actions": max_ground_actions}
        scenario = load_scenario(domain_dir, **kw)
        # a person follows no strategy of the bank: a session names no goal
        return Domain(HIDESEEK, Path(domain_dir).name, scenario, (), tuple(SEEKERS), COMPASS, MOVES)
    from cdp_symbolic.compiler.pipeline import load

    kw = {} if max_ground_actions is None else {"max_ground_actions": max_ground_actions}
    return collab_domain(load(domain_dir, parse_up=False, **kw), domain_dir)


def collab_domain(dom: Any, domain_dir: str | Path) -> Domain:
    """A loaded cooking domain (compiler.pipeline.load) as the server's Domain."""
    from cdp_symbolic.baselines.registry import METHODS

    return Domain(
        COLLAB,
        dom.name,
        dom,
        tuple(dom.bank.names),
        tuple(METHODS),
        load_aliases(domain_dir),
        frozenset(dom.bank.vocab.steps),
    )


class LiveGame:
    """One episode, the person in the first seat, a method in the second."""

    def __init__(self, domain: Domain, session: Any) -> None:
        self.domain = domain
        self.session = session
        self.human, self.robot = domain.seats
        self._state: int | None = None

    # -- making one ---------------------------------------------------------------

    @classmethod
    def open(
        cls,
        domain: Domain,
        method: str,
        options: Any,
        seed: int,
        goal: str | None,
        trial: int,
        turns: list[tuple[str, str | None]] | None = None,
    ) -> LiveGame:
        """A new episode, or (``turns``) the stored one rebuilt exactly."""
        from cdp_symbolic import session as api

        if domain.kind == COLLAB:
            key = (id(options), seed)
            wb = domain.workbenches.get(key)
            if wb is None:
                if len(domain.workbenches) >= WORKBENCHES:
                    domain.workbenches.pop(next(iter(domain.workbenches)))
                wb = api.Workbench(domain.loaded.task, domain.loaded.bank, options, seed)
                domain.workbenches[key] = wb
            kw = {"workbench": wb}
            cls_ = api.CollabSession
        else:
            kw = {}
            cls_ = api.HideSeekSession
        if turns is None:
            s = cls_(domain.loaded, method, options, seed, goal=goal, trial=trial, **kw)
        else:
            s = cls_.resume(domain.loaded, method, options, seed, goal, turns, trial=trial, **kw)
        return cls(domain, s)

    # -- the turn ---------------------------------------------------------------------

    @property
    def turn(self) -> str:
        """``"human"`` (the person's) or ``"robot"``."""
        return "human" if self.session.turn == self.human else "robot"

    @property
    def finished(self) -> bool:
        return bool(self.session.finished)

    def done(self) -> list[tuple[str, str]]:
        return [(a, s) for a, s in self.session.done]

    def legal(self) -> list[str]:
        if self.finished or self.turn != "human":
            return []
        return list(self.session.legal(self.human))

    def canonical(self, step: str) -> str:
        """A step as the Session API spells it (hide-and-seek: ``n`` is ``N``)."""
        step = " ".join(step.split())
        if self.domain.kind == HIDESEEK:
            return "stay" if step.lower() == "stay" else step.upper()
        return step

    def is_step(self, step: str) -> bool:
        """Whether ``step`` names a step of this domain at all (legal now or not)."""
        return step in self.domain.vocab or step in self.session.legal(self.human)

    def observe(self, step: str) -> None:
        """The person's step; raises CdpInputError (nothing changed) if it is refused."""
        self.session.observe(self.human, step)
        self._state = None

    def robot_move(self) -> RobotMove:
        p = self.session.robot_turn()
        self._state = None
        internals = {
            "belief_top": [[g, round(float(b), 6)] for g, b in p.belief_top],
            "M": round(float(p.M), 6),
            "is_cdp": bool(p.is_cdp),
            "terms": {k: round(float(v), 6) for k, v in p.chosen_terms.items()},
            "runner_up": None
            if p.runner_up is None
            else [p.runner_up[0], {k: round(float(v), 6) for k, v in p.runner_up[1].items()}],
        }
        return RobotMove(p.step, p.why, plain_why(p.step, self.domain.kind), internals)

    # -- what the page draws ----------------------------------------------------------

    def view(self) -> dict[str, Any]:
        if self.domain.kind == HIDESEEK:
            return {"kind": HIDESEEK, **self.session.hider_view()}
        task = self.domain.loaded.task
        if self._state is None:
            self._state = state_after(task, self.done())
        return {"kind": COLLAB, **state_view(task, self._state, self.domain.aliases.labels)}

    def metrics(self) -> dict[str, Any]:
        return dict(self.session.metrics())


def refuse(err: Exception) -> str:
    """The message of a refused step (the Session API raises CdpInputError)."""
    if isinstance(err, CdpInputError):
        return err.message
    return str(err)
