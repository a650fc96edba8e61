"""Semantic checks: every linearization executes in the PDDL model (SPEC §2).

Breadth-first over (done-set, PDDL state) pairs from the initial state: every enabled
step must be applicable for every agent that can perform it, and every complete
done-set must satisfy the goal condition. Breadth-first order makes the first failure
a shortest counterexample prefix. Past ``limit`` pairs the check falls back to
``samples`` uniformly drawn linearizations with random agents, and says so.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from cdp_symbolic.grounding.task import GroundTask
from cdp_symbolic.policies.bank import GoalBank
from cdp_symbolic.policies.sampling import sample_sequence


@dataclass(frozen=True, slots=True)
class CheckResult:
    """Outcome of the executability check of one goal."""

    goal: str
    ok: bool
    exact: bool
    states: int
    counterexample: tuple[tuple[str, str], ...] = ()
    reason: str = ""

    def describe(self) -> str:
        how = f"exact over {self.states} states" if self.exact else f"{self.states} samples"
        if self.ok:
            return f"executable ({how})"
        steps = ", ".join(f"{a}:{s}" for a, s in self.counterexample)
        return f"{self.reason} after [{steps}] ({how})"


def _condition_ok(task: GroundTask, goal: GoalBank, state: int) -> bool:
    for positive, atom in goal.goal.condition:
        idx = task.atom_index(atom)
        holds = idx is not None and bool((state >> idx) & 1)
        if holds != positive:
            return False
    return True


def _actions(task: GroundTask, step: str) -> list[tuple[str, int]]:
    return [(str(ag), i) for ag in task.agents_for(step)
            if (i := task.step_action(ag, step)) is not None]


def check_executable(task: GroundTask, goal: GoalBank, limit: int, samples: int,
                     rng: np.random.Generator) -> CheckResult:
    """Check goal ``goal`` exactly (below ``limit`` pairs) or by sampling."""
    names = goal.vocab.steps
    start = (0, task.init)
    parent: dict[tuple[int, int], tuple[tuple[int, int], tuple[str, str]] | None] = {start: None}
    queue = deque([start])

    def trail(node: tuple[int, int], last: tuple[str, str] | None) -> tuple[tuple[str, str], ...]:
        out = [last] if last else []
        while parent[node] is not None:
            node, turn = parent[node]  # type: ignore[misc]
            out.append(turn)
        return tuple(reversed(out))

    masks = {b: [(ag, task.actions[a]) for ag, a in _actions(task, names[b])] for b in goal.bits}
    while queue:
        node = queue.popleft()
        done, state = node
        if goal.is_complete(done):
            if not _condition_ok(task, goal, state):
                return CheckResult(goal.name, False, True, len(parent), trail(node, None),
                                   "goal condition not satisfied")
            continue
        for b in goal.enabled(done):
            if not masks[b]:
                return CheckResult(goal.name, False, True, len(parent),
                                   trail(node, ("?", names[b])), "no agent can perform the step")
            nd = done | (1 << b)
            for agent, act in masks[b]:
                if state & act.pre_pos != act.pre_pos or state & act.pre_neg:
                    return CheckResult(goal.name, False, True, len(parent),
                                       trail(node, (agent, names[b])), "step not applicable")
                nxt = (nd, (state & ~act.delete) | act.add)
                if nxt not in parent:
                    parent[nxt] = (node, (agent, names[b]))
                    queue.append(nxt)
        if len(parent) > limit:
            return _check_sampled(task, goal, samples, rng)
    return CheckResult(goal.name, True, True, len(parent))


def _check_sampled(task: GroundTask, goal: GoalBank, samples: int,
                   rng: np.random.Generator) -> CheckResult:
    names = goal.vocab.steps
    best: CheckResult | None = None
    for _ in range(samples):
        state, turns = task.init, []
        for b in sample_sequence(goal, rng):
            acts = _actions(task, names[b])
            agent, a = acts[int(rng.integers(len(acts)))] if acts else ("?", -1)
            turns.append((agent, names[b]))
            if a < 0 or not task.actions[a].applicable(state):
                res = CheckResult(goal.name, False, False, samples, tuple(turns),
                                  "step not applicable" if a >= 0 else "no agent can perform")
                best = res if best is None or len(turns) < len(best.counterexample) else best
                break
            state = task.successor(state, a)
        else:
            if not _condition_ok(task, goal, state):
                res = CheckResult(goal.name, False, False, samples, tuple(turns),
                                  "goal condition not satisfied")
                best = res if best is None or len(turns) < len(best.counterexample) else best
    return best or CheckResult(goal.name, True, False, samples)


def check_no_dead_ends(task: GroundTask, goal: GoalBank, rng: np.random.Generator,
                       samples: int, robot: str = "robot", human: str = "human") -> CheckResult:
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
                apps = [i for i in task.applicable(state) if task.actions[i].agent == robot
                        and not (done >> index[task.actions[i].step]) & 1]
                if not apps:
                    continue
                a = apps[int(rng.integers(len(apps)))]
            if a is None or not task.actions[a].applicable(state):
                return CheckResult(goal.name, False, False, samples, tuple(turns),
                                   "the goal's next step is not applicable")
            act = task.actions[a]
            turns.append((str(act.agent), act.step))
            state, done = task.successor(state, a), done | (1 << index[act.step])
        for b in sample_sequence(goal, rng, done):
            a = task.step_action(human, names[b])
            if a is None or not task.actions[a].applicable(state):
                return CheckResult(goal.name, False, False, samples,
                                   (*turns, (human, names[b])), "dead end: step not applicable")
            state, done = task.successor(state, a), done | (1 << b)
        if not _condition_ok(task, goal, state):
            return CheckResult(goal.name, False, False, samples, tuple(turns),
                               "dead end: goal condition unreachable")
    return CheckResult(goal.name, True, False, samples)
