"""Semantic checks: every linearization executes in the PDDL model (SPEC §2).

Breadth-first over (done-set, PDDL state) pairs from the initial state: every enabled
step must be applicable for every agent that can perform it, and every complete
done-set must satisfy the goal condition. Breadth-first order makes the first failure
a shortest counterexample prefix. Past ``limit`` pairs the check falls back to
``samples`` uniformly drawn linearizations with random agents, and says so.

When nothing fails the order does not matter, only the number of pairs: a vectorised
pass over packed pairs (``moves.PackedMoves``) finds that number first, and the
ordered search runs only when it cannot (something fails, too many pairs, a goal
with choices, pairs wider than 64 bits).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from cdp_symbolic.errors import CdpInputError, Location
from cdp_symbolic.grounding.task import GroundAction, GroundTask
from cdp_symbolic.htn.model import NodeKind
from cdp_symbolic.policies.bank import GoalBank, PolicyBank
from cdp_symbolic.policies.moves import joint_key, joint_masks, pack_moves
from cdp_symbolic.policies.sampling import sample_sequence
from cdp_symbolic.types import DoneSet, State

MAX_LINES = 5
"""Failing goals given a line each in one error; the rest are counted ("and N more")."""


@dataclass(frozen=True, slots=True)
class CheckResult:
    """Outcome of the executability check of one goal."""

    goal: str
    ok: bool
    exact: bool
    states: int
    counterexample: tuple[tuple[str, str], ...] = ()
    reason: str = ""
    unmet: tuple[str, ...] = ()  # the failing step's unmet preconditions, or condition atoms
    unit: str = "states"  # what ``states`` counts when exact

    def describe(self, how: bool = True) -> str:
        """One line; ``how=False`` leaves out how it was found (``(exact over N states)``)."""
        found = f"exact over {self.states} {self.unit}" if self.exact else f"{self.states} samples"
        tail = f" ({found})" if how else ""
        if self.ok:
            return f"executable{tail}"
        if not self.counterexample and not self.unmet and self.reason.startswith("no proof"):
            return self.reason  # an unproved goal: the reason says it all
        if self.is_stuck:
            steps = ", ".join(f"{a}:{s}" for a, s in self.counterexample)
            return f"{self.reason} after [{steps}]{tail}"
        turns = self.counterexample if self.is_condition else self.counterexample[:-1]
        steps = ", ".join(f"{a}:{s}" for a, s in turns)
        unmet = ", ".join(self.unmet)
        if self.is_condition:
            return f"{self.reason} after [{steps}]: unmet {unmet or '?'}{tail}"
        agent, step = self.counterexample[-1] if self.counterexample else ("?", "?")
        why = f": unmet precondition {unmet}" if unmet else ""
        who = f" for {agent}" if agent != "?" else ""
        return f"{self.reason}: {step}{who} after [{steps}]{why}{tail}"

    @property
    def step(self) -> str | None:
        """The step that failed (None when the goal condition failed)."""
        if not self.counterexample or self.is_condition or self.is_stuck:
            return None
        return self.counterexample[-1][1]

    @property
    def is_condition(self) -> bool:
        return "condition" in self.reason

    @property
    def is_stuck(self) -> bool:
        """The human had no step left to take (the counterexample is the whole history)."""
        return self.reason.startswith("dead end: no step")


def unmet_preconditions(task: GroundTask, act: GroundAction, state: State) -> tuple[str, ...]:
    """The positive preconditions of ``act`` false in ``state``, then ``(not a)`` for the
    negative ones true in it."""
    pos = [
        task.atoms[i]
        for i in range(len(task.atoms))
        if (act.pre_pos >> i) & 1 and not (state >> i) & 1
    ]
    neg = [
        f"(not {task.atoms[i]})"
        for i in range(len(task.atoms))
        if (act.pre_neg >> i) & 1 and (state >> i) & 1
    ]
    return (*pos, *neg)


def unmet_condition(task: GroundTask, goal: GoalBank, state: State) -> tuple[str, ...]:
    out = []
    for positive, atom in goal.goal.condition:
        idx = task.atom_index(atom)
        holds = idx is not None and bool((state >> idx) & 1)
        if holds != positive:
            out.append(atom if positive else f"(not {atom})")
    return tuple(out)


def failure_location(goal: GoalBank, res: CheckResult) -> Location:
    """Where to point: the failing step's line in the spec, else the condition's.

    The loader keeps a location per node and per goal name; a goal condition's own line
    (``condition`` or ``add_condition``) is used when the goal carries it as
    ``condition_where``, else the goal's name.
    """
    step = res.step
    if step is not None:
        for n in goal.goal.htn.walk():
            if n.kind is NodeKind.STEP and n.step == step and n.where.line is not None:
                return n.where
    if res.is_condition and res.unmet:
        for (positive, atom), loc in zip(
            goal.goal.condition, goal.goal.condition_where, strict=False
        ):
            if (atom if positive else f"(not {atom})") == res.unmet[0]:
                return loc
    return goal.goal.where


def input_error(bank: PolicyBank, failures: list[CheckResult]) -> CdpInputError:
    """One error for failed checks: a ``path:line:col`` line per distinct failure, up to
    MAX_LINES. Goals that fail alike at the same place (variants sharing a base's step
    or condition, with the same counterexample) share one line that names them all, so
    no error is said twice."""
    groups: dict[tuple[Location, str], list[CheckResult]] = {}
    for f in failures:
        key = (failure_location(bank[f.goal], f), f.describe(how=False))
        groups.setdefault(key, []).append(f)
    located = []
    for (loc, text), fs in groups.items():
        full = {f.describe() for f in fs}  # how each was found, when that is the same too
        located.append(
            (loc, f"{_goal_names([f.goal for f in fs])}: {full.pop() if len(full) == 1 else text}")
        )
    (first, text), rest = located[0], located[1:MAX_LINES]
    lines = [text, *(f"{loc}: error: {msg}" for loc, msg in rest)]
    if len(located) > MAX_LINES:
        lines.append(f"and {len(located) - MAX_LINES} more failing goals")
    return CdpInputError("\n".join(lines), path=first.path, line=first.line, col=first.col)


def _goal_names(names: list[str]) -> str:
    if len(names) == 1:
        return f"goal {names[0]!r}"
    shown = ", ".join(repr(n) for n in names[:3])
    more = f" and {len(names) - 3} more" if len(names) > 3 else ""
    return f"goals {shown}{more}"


def _condition_ok(task: GroundTask, goal: GoalBank, state: State) -> bool:
    for positive, atom in goal.goal.condition:
        idx = task.atom_index(atom)
        holds = idx is not None and bool((state >> idx) & 1)
        if holds != positive:
            return False
    return True


def _actions(task: GroundTask, step: str) -> list[tuple[str, int]]:
    return [
        (str(ag), i)
        for ag in task.agents_for(step)
        if (i := task.step_action(ag, step)) is not None
    ]


Edge = tuple[int, int, int, int, int, tuple[str, str], int]
"""One way to do a step: :func:`joint_masks` ``(care, want, keep, add)``, the step's
bit, the turn ``(agent, step)`` and the action (-1: no agent can do the step)."""


def _edges(task: GroundTask, goal: GoalBank) -> list[tuple[Edge, ...]]:
    """Per step bit of ``goal``, its doers in agent order as edges.

    A doer with the same masks as an earlier one is left out: it would pass the same
    test and reach the same pair. A step without doers gets one edge that no key
    passes, so that the failure branch names it.
    """
    names = goal.vocab.steps
    out: list[tuple[Edge, ...]] = [()] * len(names)
    for b in goal.bits:
        edges: list[Edge] = []
        seen: set[tuple[int, int, int, int]] = set()
        for ag in task.agents_for(names[b]):
            a = task.step_action(ag, names[b])
            masks = None if a is None else joint_masks(task, goal.vocab, a)
            if masks is not None and masks not in seen:
                seen.add(masks)
                edges.append((*masks, b, (str(ag), names[b]), a))
        out[b] = tuple(edges) or ((0, 1, 0, 0, b, ("?", names[b]), -1),)
    return out


def check_executable(
    task: GroundTask, goal: GoalBank, limit: int, samples: int, rng: np.random.Generator
) -> CheckResult:
    """Check goal ``goal`` exactly (below ``limit`` pairs) or by sampling.

    In the ordered search a pair is one joint key (:func:`joint_key`) and each queued
    pair carries its enabled steps as a mask (:meth:`GoalBank.enabled_after`).
    """
    edges = _edges(task, goal)
    pairs = _pairs_if_all_open(task, goal, edges, limit)
    if pairs is not None:  # what the search below returns when nothing fails
        return CheckResult(goal.name, True, True, pairs)
    shift = len(task.atoms)
    start = joint_key(task, task.init, DoneSet(0))
    parent: dict[int, tuple[int, tuple[str, str]] | None] = {start: None}
    queue = deque([(start, goal.enabled_mask(DoneSet(0)))])
    pop, push, after = queue.popleft, queue.append, goal.enabled_after
    full = None if goal.root.has_choice else goal.mask << shift

    def trail(node: int, last: tuple[str, str] | None) -> tuple[tuple[str, str], ...]:
        out = [last] if last else []
        while (up := parent[node]) is not None:
            node, turn = up
            out.append(turn)
        return tuple(reversed(out))

    def failed(
        node: int, reason: str, last: tuple[str, str] | None, unmet: tuple[str, ...] = ()
    ) -> CheckResult:
        return CheckResult(goal.name, False, True, len(parent), trail(node, last), reason, unmet)

    while queue:
        node, en = pop()
        if (node & full == full) if full is not None else goal.is_complete(DoneSet(node >> shift)):
            state = State(node & ((1 << shift) - 1))
            if not _condition_ok(task, goal, state):
                unmet = unmet_condition(task, goal, state)
                return failed(node, "goal condition not satisfied", None, unmet)
            continue
        rest = en
        while rest:
            low = rest & -rest
            rest ^= low
            for care, want, keep, add, b, turn, a in edges[low.bit_length() - 1]:
                if node & care != want:
                    if a < 0:
                        return failed(node, "no agent can perform the step", turn)
                    state = State(node & ((1 << shift) - 1))
                    unmet = unmet_preconditions(task, task.actions[a], state)
                    return failed(node, "step not applicable", turn, unmet)
                nxt = (node & keep) | add
                if nxt not in parent:
                    parent[nxt] = (node, turn)
                    push((nxt, after(en, node >> shift, b)))
        if len(parent) > limit:
            return _check_sampled(task, goal, samples, rng)
    return CheckResult(goal.name, True, True, len(parent))


_CHUNK = 1 << 14  # pairs expanded at once by the vectorised pass


def _pairs_if_all_open(
    task: GroundTask, goal: GoalBank, edges: list[tuple[Edge, ...]], limit: int
) -> int | None:
    """The number of reachable pairs when every enabled step is open for all its doers
    everywhere, every complete pair meets the condition and there are at most
    ``limit`` pairs; else None (the ordered search then finds what fails first).

    Unordered and vectorised: level by level (a level: one |D|), on packed rows
    (:class:`PackedMoves`). Goals without a fast table are left to the search.
    """
    doers = [(b, a) for b in goal.bits for *_, _, a in edges[b]]  # (step bit, action)
    if goal.fast is None or any(a < 0 for _, a in doers):
        return None
    moves = pack_moves(task, goal.vocab, [a for _, a in doers], goal.bits, task.init)
    if moves is None:
        return None
    column = {b: j for j, b in enumerate(goal.bits)}
    owner = np.array([column[b] for b, _ in doers], np.intp)  # each doer's step column
    full = np.uint64((1 << len(goal.bits)) - 1)
    rows, pairs = np.array([moves.pack(task.init, DoneSet(0))], np.uint64), 1
    while len(rows):
        done = moves.done_sets(rows)
        for r in np.flatnonzero(done == full):
            if not _condition_ok(task, goal, moves.unpack(rows[r])[0]):
                return None
        enabled = goal.enabled_rows(done)[:, owner]
        found = []
        for lo in range(0, len(rows), _CHUNK):
            node, act = np.nonzero(enabled[lo : lo + _CHUNK])
            here = rows[node + lo]
            if not moves.open(here, act).all():
                return None
            found.append(np.unique(moves.apply(here, act)))
        rows = found[0] if len(found) == 1 else np.unique(np.concatenate(found))
        pairs += len(rows)
        if pairs > limit:
            return None
    return pairs


def _check_sampled(
    task: GroundTask, goal: GoalBank, samples: int, rng: np.random.Generator
) -> CheckResult:
    names = goal.vocab.steps
    best: CheckResult | None = None
    for _ in range(samples):
        state, turns = task.init, []
        for b in sample_sequence(goal, rng):
            acts = _actions(task, names[b])
            agent, a = acts[int(rng.integers(len(acts)))] if acts else ("?", -1)
            turns.append((agent, names[b]))
            if a < 0 or not task.actions[a].applicable(state):
                res = CheckResult(
                    goal.name,
                    False,
                    False,
                    samples,
                    tuple(turns),
                    "step not applicable" if a >= 0 else "no agent can perform",
                    unmet_preconditions(task, task.actions[a], state) if a >= 0 else (),
                )
                best = res if best is None or len(turns) < len(best.counterexample) else best
                break
            state = task.successor(state, a)
        else:
            if not _condition_ok(task, goal, state):
                res = CheckResult(
                    goal.name,
                    False,
                    False,
                    samples,
                    tuple(turns),
                    "goal condition not satisfied",
                    unmet_condition(task, goal, state),
                )
                best = res if best is None or len(turns) < len(best.counterexample) else best
    return best or CheckResult(goal.name, True, False, samples)


def check_no_dead_ends(
    task: GroundTask,
    goal: GoalBank,
    rng: np.random.Generator,
    samples: int,
    robot: str = "robot",
    human: str = "human",
) -> CheckResult:
    """Wrong robot steps never make ``goal`` unreachable (SPEC §2, kitchen requirement).

    Each sample plays a random joint prefix (the human follows ``goal``, the robot does
    any applicable step, wrong ones included), then requires a uniformly drawn
    completion of the goal's remaining steps to execute and satisfy the condition.
    """
    names, index = goal.vocab.steps, goal.vocab.index
    for _ in range(samples):
        state, done, turns = task.init, 0, []
        for _k in range(int(rng.integers(0, 2 * len(goal.bits) + 1))):
            if goal.is_complete(done):
                break
            if len(turns) % 2 == 0:
                en = goal.enabled(done)
                b = en[int(rng.integers(len(en)))]
                a = task.step_action(human, names[b])
            else:
                apps = [
                    i
                    for i in task.applicable(state)
                    if task.actions[i].agent == robot
                    and not (done >> index[task.actions[i].step]) & 1
                ]
                if not apps:
                    continue
                a = apps[int(rng.integers(len(apps)))]
            if a is None or not task.actions[a].applicable(state):
                return CheckResult(
                    goal.name,
                    False,
                    False,
                    samples,
                    tuple(turns),
                    "the goal's next step is not applicable",
                )
            act = task.actions[a]
            turns.append((str(act.agent), act.step))
            state, done = task.successor(state, a), done | (1 << index[act.step])
        for b in sample_sequence(goal, rng, done):
            a = task.step_action(human, names[b])
            if a is None or not task.actions[a].applicable(state):
                return CheckResult(
                    goal.name,
                    False,
                    False,
                    samples,
                    (*turns, (human, names[b])),
                    "dead end: step not applicable",
                    unmet_preconditions(task, task.actions[a], state) if a is not None else (),
                )
            state, done = task.successor(state, a), done | (1 << b)
        if not _condition_ok(task, goal, state):
            return CheckResult(
                goal.name,
                False,
                False,
                samples,
                tuple(turns),
                "dead end: goal condition unreachable",
                unmet_condition(task, goal, state),
            )
    return CheckResult(goal.name, True, False, samples)
