"""Episodes replayed on unified-planning's simulator and on pddlgym (from check_kitchen.py).

A few seeded joint episodes per domain: the human follows a uniformly drawn
linearization of a goal, the robot takes a random applicable step (wrong ones
included) every other turn, then the human finishes. Every step must be applicable
in both engines, the states must agree with our task's after every step, and the end
state must satisfy the goal condition in both.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_grounding_crosscheck import GymOracle, UpOracle

from cdp_symbolic.policies.sampling import sample_sequence

EPISODES = 2  # per domain, over different goals


def _episode(dom: Any, goal_index: int, rng: np.random.Generator) -> list[int]:
    """Action indices of one joint episode (human first) that completes the goal."""
    task, g = dom.task, dom.bank.goals[goal_index]
    index, names = g.vocab.index, g.vocab.steps
    state, done, acts = task.init, 0, []
    while not g.is_complete(done):
        if len(acts) % 2 == 1 and "robot" in task.agents:
            apps = [
                i
                for i in task.applicable(state)
                if task.actions[i].agent == "robot"
                and not (done >> index[task.actions[i].step]) & 1
            ]
            a = apps[int(rng.integers(len(apps)))] if apps else None
        else:
            a = task.step_action("human", names[sample_sequence(g, rng, done)[0]])
        if a is None:
            continue
        assert task.actions[a].applicable(state), task.actions[a].name
        acts.append(a)
        state, done = task.successor(state, a), done | (1 << index[task.actions[a].step])
    return acts


def _holds(dom: Any, goal_index: int, atoms: frozenset[str]) -> bool:
    return all(
        (atom in atoms) == positive for positive, atom in dom.bank.goals[goal_index].goal.condition
    )


@pytest.mark.parametrize("which", ["kitchen", "furniture"])
def test_episodes_agree_on_up_and_pddlgym(which, request, tmp_path, monkeypatch) -> None:
    dom = request.getfixturevalue(which)
    sys.modules.setdefault("gym_notices", None)
    import pddlgym.spaces

    shm = tmp_path / "shm"  # pddlgym leaks two temp files per env into /dev/shm
    shm.mkdir()
    monkeypatch.setattr(pddlgym.spaces, "TMP_PDDL_DIR", str(shm))
    up = UpOracle(dom.model.problem)
    gym = GymOracle(Path(dom.model.domain_path), Path(dom.model.problem_path), tmp_path)
    rng = np.random.default_rng(20240607)
    task = dom.task
    picks = rng.choice(len(dom.bank), size=EPISODES, replace=False)
    wrong_steps = 0
    for gi in picks:
        acts = _episode(dom, int(gi), rng)
        wrong_steps += sum(task.actions[a].step not in dom.bank.goals[gi].goal.steps for a in acts)
        state, up_state, gym_state = task.init, up.init(), gym.start
        for a in acts:
            name = task.actions[a].name
            up_next, gym_next = up.successors(up_state), gym.successors(gym_state)
            assert name in up_next and name in gym_next, name
            state, up_state, gym_state = task.successor(state, a), up_next[name], gym_next[name]
            atoms = task.state_atoms(state)
            assert up.atoms(up_state) == atoms and gym.atoms(gym_state) == atoms, name
        assert _holds(dom, int(gi), up.atoms(up_state))
        assert _holds(dom, int(gi), gym.atoms(gym_state))
    assert wrong_steps > 0  # the episodes did exercise wrong robot steps
