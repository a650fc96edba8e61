"""A live (or simulated) collaborative session: the one episode loop (issue 21).

:class:`CollabSession` wraps :class:`cdp_symbolic.scenarios.collab.Play`, the loop that
``cdp eval`` and ``cdp play`` drive too, with the seat of the human open to a person,
a robot stack or the simulated human. Everything a participant's reply needs comes out
of :meth:`CollabSession.propose` (the robot's step and why); :meth:`resume` rebuilds a
stored session exactly, random streams included.

The random streams are those of ``cdp eval``'s episode ``(seed, goal, trial)``
(:func:`episode_rng`); a session whose human's goal is unknown uses ``goal`` index
``len(bank)`` in that seed sequence. A live human draws nothing, so a method whose
search itself draws from the episode's stream (only ``--human-model sampled``) sees
other draws than in the simulated episode with the same seed; every other method's
robot makes the same decisions on the same turns (``tests/test_session.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cdp_symbolic.baselines.registry import METHODS, resolve
from cdp_symbolic.baselines.registry import get as get_method
from cdp_symbolic.errors import CdpInputError, suggest
from cdp_symbolic.evaluation.metrics import episode_metrics
from cdp_symbolic.evaluation.options import EvalOptions
from cdp_symbolic.grounding.task import GroundTask
from cdp_symbolic.htn.sexpr import SExprError, parse_step
from cdp_symbolic.inference.belief import top_k
from cdp_symbolic.inference.cdp import History, score
from cdp_symbolic.inference.divergence import default_theta
from cdp_symbolic.inference.tracker import Tracker
from cdp_symbolic.planning.tree import Expander
from cdp_symbolic.policies.bank import PolicyBank
from cdp_symbolic.scenarios.collab import Context, Decision, Episode, Play

__all__ = [
    "CollabSession",
    "IllegalMove",
    "Proposal",
    "Workbench",
    "episode_rng",
    "fit_ngram",
]

TOP_K = 3
DIVERGENCE = "tv"  # M(s, H) in a proposal's reasons: cdp belief's default


class IllegalMove(CdpInputError):
    """A step the session refuses: unknown, not legal now, the other agent's turn, or
    the session is finished. The session is unchanged."""


def episode_rng(seed: int, goal: int, trial: int) -> np.random.Generator:
    """Episode ``(seed, goal, trial)``'s generator: every method faces the same draws."""
    return np.random.default_rng(np.random.SeedSequence([seed, goal, trial]))


NGRAM_N = 4
NGRAM_SAMPLES = 300


def fit_ngram(
    bank: PolicyBank, seed: int, samples: int = NGRAM_SAMPLES, n: int = NGRAM_N
) -> Callable[[list[str], set[str]], dict[str, float]]:
    """The paper's n-gram next-step model, fitted offline on uniform samples per goal."""
    from cdp_symbolic.inference.ngram import NGramModel
    from cdp_symbolic.policies.sampling import sample_steps

    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x9E3779B9]))
    model = NGramModel(n=n, backoff=False).fit(
        s for g in bank.goals for s in sample_steps(g, rng, samples)
    )

    def predict(history: list[str], done: set[str]) -> dict[str, float]:
        return model.next_steps(history, exclude=done)[0]

    return predict


# entries in one method's search cache before a Workbench starts a fresh one (a cache
# changes only speed, never a decision)
CACHE_LIMIT = 500_000


def _cache_size(ex: Expander) -> int:
    return sum(
        len(getattr(ex, name, ())) for name in ("_lik", "_cands", "_open", "_step_lik", "_replies")
    )


@dataclass
class Workbench:
    """What sessions on one domain under one study configuration share: the task and
    bank, the options, the seed (the n-gram model is fitted from it), a learned
    predictor, and one search cache (``Expander``) per method. Sharing changes only
    speed, never a decision."""

    task: GroundTask
    bank: PolicyBank
    options: EvalOptions = field(default_factory=EvalOptions)
    seed: int = 0
    predictor: Any = None
    expanders: dict[str, Expander] = field(default_factory=dict)
    ngram: Callable[[list[str], set[str]], dict[str, float]] | None = None

    def expander(self, method: str) -> Expander:
        m = get_method(method)
        tree = self.options.tree(m.tree)
        if self.options.needs_ngram(m.tree) and self.ngram is None:
            self.ngram = fit_ngram(self.bank, self.seed)
        ex = self.expanders.get(method)
        if ex is not None and _cache_size(ex) > CACHE_LIMIT:
            ex = None  # bounded memory for a long-lived server: start a fresh cache
        if ex is None:
            ex = Expander(
                self.task, self.bank, tree, ngram=self.ngram, hazard=self.options.filter_hazard
            )
            self.expanders[method] = ex
        return ex

    def belief_fn(self) -> Callable[[list[str]], np.ndarray] | None:
        if self.predictor is None:
            return None
        predictor = self.predictor

        def belief_fn(steps: list[str]) -> np.ndarray:
            return predictor.predict_proba([steps])[0]

        return belief_fn


@dataclass(frozen=True, slots=True)
class Proposal:
    """The robot's step for the current state, with its reasons."""

    step: str | None  # "(gather oats)"; None: pass
    why: str  # one plain-English line a participant can read
    belief_top: tuple[tuple[str, float], ...]  # top-k (goal, probability), k = 3
    M: float  # M(s, H) at the current state (total variation, over the live goals)
    is_cdp: bool  # M > theta (cdp belief's default theta for the live goals)
    chosen_terms: dict[str, float]  # cost terms of the chosen first move
    runner_up: tuple[str | None, dict[str, float]] | None  # next-best first move, its terms

    def to_json(self) -> dict[str, Any]:
        return {
            "step": self.step,
            "why": self.why,
            "belief_top": [[g, p] for g, p in self.belief_top],
            "M": self.M,
            "is_cdp": self.is_cdp,
            "chosen_terms": dict(self.chosen_terms),
            "runner_up": None
            if self.runner_up is None
            else [self.runner_up[0], dict(self.runner_up[1])],
        }


def _canonical(step: str) -> str:
    try:
        name, args = parse_step(step)
    except SExprError as err:
        raise IllegalMove(f"expected a step like '(gather oats)', found {step!r}: {err}") from err
    return "(" + " ".join((name, *args)) + ")"


def _method_name(method: str) -> str:
    name = resolve(method)[0]
    if name not in METHODS:
        raise CdpInputError(
            f"unknown method {method!r}", param="method", hint=suggest(method, list(METHODS))
        )
    return name


class CollabSession:
    """One collaborative episode, turn by turn; the human moves first.

    ``goal``: the human's goal (a name or a bank index), required for a simulated human
    and for the oracle; None: unknown (a person who has not said), then the session
    finishes when a goal the belief allows is complete. ``simulated_human``: the human's
    steps are drawn (:meth:`human_turn`) exactly as ``cdp eval`` draws them.
    ``workbench``: caches shared with other sessions on the same domain and options.
    """

    def __init__(
        self,
        domain: Any,
        method: str,
        options: EvalOptions | None = None,
        seed: int = 0,
        goal: str | int | None = None,
        simulated_human: bool = False,
        trial: int = 0,
        *,
        predictor: Any = None,
        workbench: Workbench | None = None,
    ) -> None:
        options = options if options is not None else EvalOptions()
        if workbench is None:
            workbench = Workbench(domain.task, domain.bank, options, seed, predictor)
        self.workbench = wb = workbench
        bank = wb.bank
        self.method = _method_name(method)
        self.seed, self.trial = seed, trial
        self.simulated_human = simulated_human
        gi: int | None
        if goal is None:
            gi = None
        elif isinstance(goal, int) and not isinstance(goal, bool):
            if not 0 <= goal < len(bank):
                raise CdpInputError(f"goal index {goal} outside 0..{len(bank) - 1}", param="goal")
            gi = goal
        else:
            if goal not in bank.names:
                raise CdpInputError(
                    f"unknown goal {goal!r}", param="goal", hint=suggest(str(goal), bank.names)
                )
            gi = bank.index(goal)
        if gi is None and simulated_human:
            raise CdpInputError("a simulated human needs a goal", param="goal")
        m = get_method(self.method)
        if gi is None and self.method == "oracle":
            raise CdpInputError("the oracle needs the human's goal", param="goal")
        opts = wb.options
        ctx = Context(
            Tracker(
                wb.task,
                bank,
                epsilon=opts.epsilon,
                predictor=wb.belief_fn(),
                hazard=opts.filter_hazard,
            ),
            wb.expander(self.method),
            gi,
        )
        rng = episode_rng(seed, len(bank) if gi is None else gi, trial)
        self.play = Play(
            ctx,
            m.build(bank, opts.cost_options()),
            gi,
            rng,
            self.method,
            trial,
            opts.epsilon,
            opts.switching() if simulated_human else None,
        )
        self._proposal: Proposal | None = None

    # -- state ---------------------------------------------------------------------

    @property
    def bank(self) -> PolicyBank:
        return self.workbench.bank

    @property
    def human(self) -> str:
        return self.play.human

    @property
    def robot(self) -> str:
        return self.play.robot

    @property
    def turn(self) -> str:
        """``"human"`` or ``"robot"``: who moves next."""
        return "human" if self.play.human_next else "robot"

    def _agent(self, agent: str) -> str:
        """The task's agent name for a seat ("human" / "robot" or the task's names)."""
        if agent in ("human", self.human):
            return self.human
        if agent in ("robot", self.robot):
            return self.robot
        raise IllegalMove(f"unknown agent {agent!r}; expected 'human' or 'robot'")

    @property
    def finished(self) -> bool:
        """The goal is complete (unknown goal: a goal the belief allows), or a live
        human is to move and has no legal step."""
        if self.play.complete:
            return True
        return not self.simulated_human and self.play.human_next and not self.legal(self.human)

    @property
    def done(self) -> list[tuple[str, str | None]]:
        """(agent, step) of every turn so far; a robot's pass has step None."""
        return [(a, s) for _, a, s, *_ in self.play.raw]

    def legal(self, agent: str) -> list[str]:
        """The steps ``agent`` may take now (applicable, not done yet), sorted. The
        robot may also pass (``observe("robot", None)``)."""
        who = self._agent(agent)
        tr, ex = self.play.ctx.tracker, self.play.ctx.expander
        return sorted(m.step for m in ex.moves(tr.state, tr.done, who))

    def belief(self) -> dict[str, float]:
        """The posterior over goals after the turns so far (the exact filter unless a
        learned predictor was given)."""
        b = self.play.ctx.tracker.belief
        return {name: float(b[i]) for i, name in enumerate(self.bank.names)}

    def episode(self) -> Episode:
        """The turns so far as ``cdp eval``'s episode record."""
        return self.play.episode()

    def metrics(self) -> dict[str, float]:
        """The per-episode metrics ``cdp eval`` reports (``evaluation.metrics``)."""
        return episode_metrics(self.play.episode())

    # -- moves ---------------------------------------------------------------------

    def observe(self, agent: str, step: str | None) -> None:
        """Apply ``agent``'s ``step`` (None: the robot passes). Raises
        :class:`IllegalMove` and changes nothing for an unknown step, a step not legal
        now, the other agent's turn, a simulated human's seat, or a finished session."""
        who = self._agent(agent)
        if self.finished:
            raise IllegalMove("the session is finished")
        seat = "human" if who == self.human else "robot"
        if seat != self.turn:
            raise IllegalMove(f"it is the {self.turn}'s turn, not the {seat}'s")
        if seat == "human" and self.simulated_human:
            raise IllegalMove("this session's human is simulated: its steps are drawn")
        if step is None:
            if seat == "human":
                raise IllegalMove("the human cannot pass")
            self._apply_robot(None)
            return
        canon = _canonical(step)
        if canon not in self.bank.vocab.index:
            raise IllegalMove(
                f"unknown step {step!r}", hint=suggest(canon, list(self.bank.vocab.steps))
            )
        legal = self.legal(who)
        if canon not in legal:
            raise IllegalMove(f"step {canon} is not legal for the {seat} now")
        if seat == "robot":
            self._apply_robot(canon)
        else:
            self.play.apply(who, canon)
            self._proposal = None

    def _apply_robot(self, step: str | None) -> None:
        # every robot turn is decided, proposed or not, so that the random streams
        # advance alike whoever moves the robot (and :meth:`resume` stays exact)
        pending = self.play.decide()
        mine = (pending.move.step if pending.move else None) == step
        dec = pending if mine else Decision(None, {})
        self.play.apply(self.robot, step, dec)
        self._proposal = None

    def propose(self) -> Proposal:
        """The robot's step for the current state, with its reasons; applies nothing
        (asking again returns the same proposal)."""
        if self.finished:
            raise IllegalMove("the session is finished")
        if self.turn != "robot":
            raise IllegalMove("it is the human's turn, not the robot's")
        if self._proposal is None:
            self._proposal = self._reasons(self.play.decide())
        return self._proposal

    def proposed_step(self) -> str | None:
        """The step :meth:`propose` returns (None: pass) without its reasons (no M, no
        belief top, no why line): the cheap form for a loop that needs only the step.
        The same decision (drawn once per turn), so asking consumes no randomness."""
        if self.finished:
            raise IllegalMove("the session is finished")
        if self.turn != "robot":
            raise IllegalMove("it is the human's turn, not the robot's")
        if self._proposal is not None:
            return self._proposal.step
        dec = self.play.decide()
        return dec.move.step if dec.move is not None else None

    def robot_turn(self) -> Proposal:
        """:meth:`propose`, then apply its step."""
        p = self.propose()
        self._apply_robot(p.step)
        return p

    def human_turn(self) -> str:
        """A simulated human's turn: draw its step (``cdp eval``'s draw) and apply it."""
        if not self.simulated_human:
            raise IllegalMove("this session's human is not simulated")
        if self.play.complete:
            raise IllegalMove("the session is finished")
        if self.turn != "human":
            raise IllegalMove("it is the robot's turn, not the human's")
        mv = self.play.human_turn()
        self._proposal = None
        return mv.step

    def _reasons(self, dec: Decision) -> Proposal:
        bank, tr = self.bank, self.play.ctx.tracker
        b = tr.belief
        alive = int((b > 0).sum())
        m = float(score(bank, tr.done, b, DIVERGENCE, History.CONDITIONED, human=tr.human_done))
        theta = default_theta(DIVERGENCE, alive)
        step = dec.move.step if dec.move is not None else None
        top = tuple(top_k(bank, b, TOP_K))
        chosen_cost = next((v for s, v in dec.considered if s == step), None)
        chosen = dict(dec.alternatives.get(step, {})) if step is not None else {}
        chosen.update({k: float(v) for k, v in dec.terms.items()})
        if chosen_cost is not None:
            chosen["cost"] = float(chosen_cost)
        runner: tuple[str | None, dict[str, float]] | None = None
        for s, v in dec.considered:
            if s != step:
                terms = {k: float(x) for k, x in dec.alternatives.get(s, {}).items()}
                terms["cost"] = float(v)
                runner = (s, terms)
                break
        return Proposal(
            step,
            _why(step, top, m > theta, chosen_cost, runner, len(dec.considered)),
            top,
            m,
            m > theta,
            chosen,
            runner,
        )

    # -- resume --------------------------------------------------------------------

    @classmethod
    def resume(
        cls,
        domain: Any,
        method: str,
        options: EvalOptions | None,
        seed: int,
        goal: str | int | None,
        turns: Sequence[tuple[str, str | None]],
        simulated_human: bool = False,
        trial: int = 0,
        *,
        predictor: Any = None,
        workbench: Workbench | None = None,
    ) -> CollabSession:
        """The session after the stored ``turns``, exactly: every robot turn is decided
        again (the robot decides on every turn, proposed or told, so the random streams
        advance as they did), a simulated human's steps are drawn again and must match.
        A stored turn that does not replay raises :class:`IllegalMove` naming it."""
        s = cls(
            domain,
            method,
            options,
            seed,
            goal,
            simulated_human,
            trial,
            predictor=predictor,
            workbench=workbench,
        )
        for k, (agent, step) in enumerate(turns, start=1):
            seat = "human" if s._agent(agent) == s.human else "robot"
            if seat != s.turn or s.finished:
                raise IllegalMove(f"stored turn {k} ({agent}:{step}) is out of turn")
            if seat == "robot":
                s.observe("robot", step)
            elif simulated_human:
                got = s.human_turn()
                if got != (None if step is None else _canonical(step)):
                    raise IllegalMove(
                        f"stored turn {k} ({agent}:{step}) is not the simulated human's draw {got}"
                    )
            else:
                s.observe("human", step)
        return s


def _why(
    step: str | None,
    top: tuple[tuple[str, float], ...],
    is_cdp: bool,
    cost: float | None,
    runner: tuple[str | None, dict[str, float]] | None,
    considered: int,
) -> str:
    """One line a participant can read."""
    guess = f"{top[0][0]} looks most likely ({top[0][1]:.0%})" if top else "no goal is known"
    moment = "this choice can tell the goals apart" if is_cdp else "the goals agree here"
    if step is None:
        return f"I wait: nothing I can do helps now; {guess}."
    best = f"the best of {considered} options" if considered > 1 else "my only useful option"
    if cost is not None and runner is not None and runner[0] is not None:
        best += f" (cost {cost:.3g}, next {runner[0]} at {runner[1]['cost']:.3g})"
    return f"I do {step}: {best}; {guess}; {moment}."
