"""The live-session service: the API's logic, with no web framework in it.

The FastAPI app (:mod:`cdp_symbolic.serve.app`) is a thin layer of path functions
over one :class:`Service`. Every refusal is an :class:`ApiError` (a 4xx status and a
message) raised before anything changes; every accepted turn is committed to the
:class:`~cdp_symbolic.serve.store.Store` before the reply is built.
"""

from __future__ import annotations

import re
import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

from cdp_symbolic.errors import CdpInputError, suggest
from cdp_symbolic.serve.game import Domain, LiveGame, RobotMove, plain_why
from cdp_symbolic.serve.store import SessionRow, Store
from cdp_symbolic.serve.study import Study
from cdp_symbolic.serve.text import MAX_TEXT, match

MAX_BODY = 64 * 1024
MAX_SEED = 2**63 - 1
PARTICIPANT = re.compile(r"^[A-Za-z0-9_.@-]{1,64}$")
CACHE = 256  # live episodes kept in memory; others are rebuilt from the database
MAX_TURNS = 10_000  # a bound on one episode's turns (a bug guard, never reached)


class ApiError(Exception):
    """A refused request: its HTTP status and one message; nothing was changed."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status, self.message = status, message


@dataclass
class _Live:
    game: LiveGame
    row: SessionRow
    lock: threading.Lock = field(default_factory=threading.Lock)
    turns: int = 0
    last: RobotMove | None = None  # the robot's latest move


class Service:
    """Sessions of one domain, stored in one database (see the module docstring)."""

    def __init__(
        self,
        domain: Domain,
        store: Store,
        *,
        method: str,
        options: Any,
        study: Study | None = None,
        max_open: int = 1000,
    ) -> None:
        self.domain, self.store, self.method, self.options = domain, store, method, options
        self.study, self.max_open = study, max_open
        # the belief and the robot's search are shown only when the study says so; a
        # server without a study is a researcher's or a robot stack's: it shows them
        self.show_internals = study is None or study.show_internals
        self._live: OrderedDict[str, _Live] = OrderedDict()
        self._lock = threading.Lock()
        self._create_lock = threading.Lock()
        self._resume_lock = threading.Lock()

    # -- what any page may read ------------------------------------------------------

    def info(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "domain": self.domain.name,
            "kind": self.domain.kind,
            "agent": self.domain.seats[0],
            "study": self.study.public() if self.study else None,
        }
        if self.study is None:  # a demo: the person picks; a study assigns
            out["methods"], out["method"] = list(self.domain.methods), self.method
            out["goals"] = list(self.domain.goals)
        return out

    # -- sessions -------------------------------------------------------------------

    def create(self, body: Any) -> dict[str, Any]:
        body = _object(body, {"method", "goal", "seed", "participant"})
        participant = body.get("participant")
        if not isinstance(participant, str) or not PARTICIPANT.match(participant):
            raise ApiError(
                400,
                "participant: expected 1-64 letters, digits or . _ @ -, found "
                f"{_show(participant)}",
            )
        seed, method, goal = body.get("seed"), body.get("method"), body.get("goal")
        if seed is not None and (
            not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed <= MAX_SEED
        ):
            raise ApiError(400, f"seed: expected an integer in [0, 2^63 - 1], found {_show(seed)}")
        if method is not None and method not in self.domain.methods:
            hint = (
                suggest(str(method), list(self.domain.methods)) if isinstance(method, str) else None
            )
            raise ApiError(400, f"unknown method {_show(method)}" + (f" ({hint})" if hint else ""))
        if goal is not None and goal not in self.domain.goals:
            hint = suggest(str(goal), list(self.domain.goals)) if isinstance(goal, str) else None
            raise ApiError(400, f"unknown goal {_show(goal)}" + (f" ({hint})" if hint else ""))
        with self._create_lock:
            if self.store.count_sessions(open_only=True) >= self.max_open:
                raise ApiError(503, f"the server holds {self.max_open} open sessions; try later")
            if self.study is not None:
                if method is not None or goal is not None or seed is not None:
                    raise ApiError(
                        400, "a study assigns the method, goal and seed; send only participant"
                    )
                idx = self.store.peek_participant(participant)
                plan = self.study.episodes(idx)
                k = self.store.count_sessions(participant)
                if k >= len(plan):
                    raise ApiError(
                        409, f"participant {participant} has played all {len(plan)} episodes"
                    )
                method, goal = plan[k]
                seed, trial, episode = self.study.seed, idx, k
            else:
                idx = self.store.peek_participant(participant)
                method = method or self.method
                seed = 0 if seed is None else seed
                trial, episode = idx, self.store.count_sessions(participant)
            try:
                game = LiveGame.open(self.domain, method, self.options, seed, goal, trial)
            except CdpInputError as err:
                raise ApiError(400, err.message) from err
            opening = self._robot_turns(game)  # a robot that moves first
            row, token = self.store.create(
                participant,
                self.domain.kind,
                self.domain.name,
                method,
                goal,
                seed,
                trial,
                episode,
                [_turn_record(game, m) for m in opening],
            )
            if game.finished:
                self.store.add_turns(row.id, len(opening) + 1, [], True)
        live = _Live(game, row, turns=len(opening))
        if opening:
            live.last = opening[-1]
        self._remember(row.id, live)
        return {"id": row.id, "token": token, "state": self._state(live)}

    def state(self, sid: str, token: str | None) -> dict[str, Any]:
        live = self._get(sid, token)
        with live.lock:
            return self._state(live)

    def human(self, sid: str, token: str | None, body: Any) -> dict[str, Any]:
        live = self._get(sid, token)
        body = _object(body, {"step", "text"})
        if ("step" in body) == ("text" in body):
            raise ApiError(400, 'expected exactly one of "step" or "text"')
        with live.lock:
            game = live.game
            if game.finished:
                raise ApiError(409, "the session is finished")
            if game.turn != "human":
                raise ApiError(409, "it is not the human's turn")
            text = None
            if "text" in body:
                text = body["text"]
                if not isinstance(text, str) or not text.strip():
                    raise ApiError(400, f"text: expected a non-empty string, found {_show(text)}")
                if len(text) > MAX_TEXT:
                    raise ApiError(400, f"text: expected at most {MAX_TEXT} characters")
                m = match(text, game.legal(), self.domain.aliases)
                cands = [{"step": s, "score": round(v / 100, 3)} for s, v in m.candidates]
                if m.step is None:
                    return {
                        "parsed": None,
                        "candidates": cands,
                        "robot": None,
                        "state": self._state(live),
                    }
                step = m.step
            else:
                step, cands = body["step"], []
                if not isinstance(step, str):
                    raise ApiError(400, f"step: expected a string, found {_show(step)}")
                step = game.canonical(step)
                if step not in game.legal():
                    if not game.is_step(step):
                        raise ApiError(400, f"unknown step {_show(step)}")
                    raise ApiError(409, f"the step {step} is not legal now")
            try:
                game.observe(step)
            except CdpInputError as err:
                raise ApiError(409, err.message) from err
            self._commit(live, [(game.human, step, text, None, None)])
            replies = self._robot_turns(game)
            if replies or game.finished:
                self._commit(live, [_turn_record(game, r) for r in replies])
            robot = None
            if replies:
                live.last = replies[-1]
                robot = live.last.public(self.show_internals)
            return {"parsed": step, "candidates": cands, "robot": robot, "state": self._state(live)}

    def log(self, sid: str, token: str | None) -> dict[str, Any]:
        live = self._get(sid, token)
        with live.lock:
            turns = self.store.turns(sid)
            return {
                "id": sid,
                "finished": live.game.finished,
                "turns": [t.to_json() for t in turns],
                "answers": self.store.answers(sid),
            }

    def answer(self, sid: str, token: str | None, body: Any) -> dict[str, Any]:
        """The end-of-episode questionnaire: every item once, an integer 1..scale."""
        live = self._get(sid, token)
        body = _object(body, {"answers"})
        answers = body.get("answers")
        items = [i.id for i in self.study.items] if self.study else []
        if not items:
            raise ApiError(404, "this server runs no questionnaire")
        if not isinstance(answers, dict) or set(answers) != set(items):
            raise ApiError(400, f"answers: expected an object with exactly the items {items}")
        scale = self.study.scale if self.study else 5
        for k, v in answers.items():
            if not isinstance(v, int) or isinstance(v, bool) or not 1 <= v <= scale:
                raise ApiError(
                    400, f"answers.{k}: expected an integer in [1, {scale}], found {_show(v)}"
                )
        with live.lock:
            if not live.game.finished:
                raise ApiError(409, "the questionnaire comes after the episode")
            if not self.store.answer(sid, answers):
                raise ApiError(409, "this session's questionnaire was already answered")
        return {"answers": answers}

    # -- the works ------------------------------------------------------------------

    def _robot_turns(self, game: LiveGame) -> list[RobotMove]:
        out = []
        while not game.finished and game.turn == "robot" and len(out) < MAX_TURNS:
            out.append(game.robot_move())
        return out

    def _commit(self, live: _Live, turns: list) -> None:
        self.store.add_turns(live.row.id, live.turns + 1, turns, live.game.finished)
        live.turns += len(turns)

    def _state(self, live: _Live) -> dict[str, Any]:
        game = live.game
        out = {
            "turn": game.turn,
            "done": [list(t) for t in game.done()],
            "legal": game.legal(),
            "finished": game.finished,
            "robot_last": live.last.public(self.show_internals) if live.last else None,
            "agent": game.human,
            "goal": live.row.goal,
            "view": game.view(),
        }
        if self.show_internals:
            out["internals"] = live.last.internals if live.last else None
        if self.study is not None and self.study.items:
            out["questionnaire"] = game.finished and not self.store.answers(live.row.id)
        return out

    def _remember(self, sid: str, live: _Live) -> None:
        with self._lock:
            self._live[sid] = live
            self._live.move_to_end(sid)
            while len(self._live) > CACHE:
                self._live.popitem(last=False)

    def _get(self, sid: str, token: str | None) -> _Live:
        if not token:
            raise ApiError(401, "missing token: send Authorization: Bearer TOKEN")
        if not isinstance(sid, str) or not self.store.check_token(sid, token):
            raise ApiError(403, "no session with this id and token")
        with self._lock:
            live = self._live.get(sid)
            if live is not None:
                self._live.move_to_end(sid)
                return live
        return self._resume(sid)

    def _resume(self, sid: str) -> _Live:
        """Rebuild a stored episode from its turns; finish a robot turn a crash cut off."""
        with self._resume_lock:
            with self._lock:
                if sid in self._live:  # another request rebuilt it meanwhile
                    return self._live[sid]
            row = self.store.session(sid)
            assert row is not None
            turns = self.store.turns(sid)
            try:
                game = LiveGame.open(
                    self.domain,
                    row.method,
                    self.options,
                    row.seed,
                    row.goal,
                    row.trial,
                    turns=[(t.agent, t.step) for t in turns],
                )
            except CdpInputError as err:  # another domain or toolkit version stored it
                raise ApiError(409, f"the stored session does not replay: {err.message}") from err
            live = _Live(game, row, turns=len(turns))
            robot = [t for t in turns if t.agent == game.robot]
            if robot:
                t = robot[-1]
                live.last = RobotMove(
                    t.step, t.why or "", plain_why(t.step, self.domain.kind), t.proposal or {}
                )
            replies = self._robot_turns(game)
            if replies or (game.finished and row.finished is None):
                self._commit(live, [_turn_record(game, r) for r in replies])
            if replies:
                live.last = replies[-1]
            self._remember(sid, live)
            return live


def _turn_record(game: LiveGame, move: RobotMove) -> tuple:
    return (game.robot, move.step, None, move.why, move.internals)


def _object(body: Any, keys: set[str]) -> dict[str, Any]:
    if not isinstance(body, dict):
        raise ApiError(400, f"expected a JSON object, found {type(body).__name__}")
    extra = sorted(set(body) - keys)
    if extra:
        raise ApiError(400, f"unknown field {extra[0]!r}; expected {sorted(keys)}")
    return body


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
