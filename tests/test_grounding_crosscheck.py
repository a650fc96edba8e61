"""Our successor generator against unified-planning's and pddlgym's, on seeded random walks.

At every state of a walk (restarting from init at dead ends) the three engines must
agree on the applicable ground actions and, for each of them, on the successor's
true atoms. pddlgym 0.0.7 silently drops every ground action that repeats an
argument (``spaces.LiteralActionSpace._compute_all_ground_literals`` skips them), so
it is compared with our actions minus those; unified-planning must match exactly.
"""

from __future__ import annotations

import importlib.util
import itertools
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cdp_symbolic.grounding import ground
from cdp_symbolic.pddl import problem_files, read_pddl

REPO = Path(__file__).resolve().parents[1]
WALK_STATES = 200
SEED = 20240607
# pddlgym's own STRIPS domains that fit the fragment, load with operators_as_actions
# and stay small enough for UP's (slow) simulator. Plain "blocks" names a predicate
# after each operator, which PDDLEnv refuses with operators_as_actions; its
# "blocks_operator_actions" twin is the same world. (UP 1.3's grounder crashes on
# "manylogistics", and "depot"/"hanoi" take minutes in UP's simulator.)
PDDLGYM_DOMAINS = ("blocks_operator_actions", "gripper", "tsp_operator_actions", "easynewspapers")


def _pddlgym_root() -> Path:
    spec = importlib.util.find_spec("pddlgym")
    assert spec is not None and spec.submodule_search_locations
    return Path(next(iter(spec.submodule_search_locations))) / "pddl"


def _first_problem(root: Path, domain: str) -> Path:
    folder = root / f"{domain}_test" if (root / f"{domain}_test").is_dir() else root / domain
    return sorted(folder.glob("*.pddl"))[0]


def _cases() -> list[Any]:
    root = _pddlgym_root()
    cases = [
        pytest.param(root / f"{d}.pddl", _first_problem(root, d), id=d) for d in PDDLGYM_DOMAINS
    ]
    kitchen = REPO / "domains" / "kitchen"
    if (kitchen / "domain.pddl").is_file():
        cases.append(pytest.param(kitchen / "domain.pddl", problem_files(kitchen)[0], id="kitchen"))
    return cases


def _name(head: str, args: list[str]) -> str:
    return "(" + " ".join([head, *args]) + ")"


def _repeats_an_argument(action: Any) -> bool:
    return len(set(action.args)) != len(action.args)


class UpOracle:
    """unified-planning's ``SequentialSimulator`` with states read out as atom names.

    Every ground fluent is read from the initial state; later states re-read only the
    fluents some effect mentions (no UP action can change the others), which keeps
    the kitchen's walk affordable.
    """

    def __init__(self, problem: Any) -> None:
        from unified_planning.shortcuts import SequentialSimulator

        em = problem.environment.expression_manager
        static = problem.get_static_fluents()
        ground_fluents = [
            (f in static, _name(f.name, [o.name for o in args]), em.FluentExp(f, args))
            for f in problem.fluents
            for args in itertools.product(*(problem.objects(p.type) for p in f.signature))
        ]
        self.dynamic = [(n, fe) for is_static, n, fe in ground_fluents if not is_static]
        self.sim = SequentialSimulator(problem)
        start = self.sim.get_initial_state()
        self.static_atoms = frozenset(
            n for is_static, n, fe in ground_fluents if is_static and start.get_value(fe).is_true()
        )

    def init(self) -> Any:
        return self.sim.get_initial_state()

    def atoms(self, state: Any) -> frozenset[str]:
        return self.static_atoms | {n for n, fe in self.dynamic if state.get_value(fe).is_true()}

    def successors(self, state: Any) -> dict[str, Any]:
        return {
            _name(act.name, [p.object().name for p in params]): self.sim.apply(state, act, params)
            for act, params in self.sim.get_applicable_actions(state)
        }

    def is_goal(self, state: Any) -> bool:
        return bool(self.sim.is_goal(state))


class GymOracle:
    """pddlgym's ``PDDLEnv`` (operators as actions, dynamic action space)."""

    def __init__(self, domain_file: Path, problem_file: Path, scratch: Path) -> None:
        sys.modules.setdefault("gym_notices", None)  # keep gym from printing notices
        from pddlgym.core import PDDLEnv, get_successor_state

        problems = scratch / "problems"
        problems.mkdir()
        shutil.copy(problem_file, problems / problem_file.name)
        self.env = PDDLEnv(
            str(domain_file), str(problems), operators_as_actions=True, dynamic_action_space=True
        )
        self.env.fix_problem_index(0)
        self._successor = get_successor_state
        self.start, _ = self.env.reset()
        self.objects = {o.name.lower(): o for o in self.start.objects}
        self.predicates = {name.lower(): p for name, p in self.env.domain.predicates.items()}

    @staticmethod
    def atoms(state: Any) -> frozenset[str]:
        return frozenset(
            _name(lit.predicate.name.lower(), [v.name.lower() for v in lit.variables])
            for lit in state.literals
        )

    def state_of(self, atoms: frozenset[str]) -> Any:
        """A pddlgym state holding exactly ``atoms`` (when it cannot follow our action)."""
        lits = []
        for atom in atoms:
            head, *args = atom.strip("()").split()
            lits.append(self.predicates[head](*(self.objects[a] for a in args)))
        return self.start.with_literals(frozenset(lits))

    def successors(self, state: Any) -> dict[str, Any]:
        out = {}
        for lit in self.env.action_space.all_ground_literals(state):
            name = _name(lit.predicate.name.lower(), [v.name.lower() for v in lit.variables])
            out[name] = self._successor(state, lit, self.env.domain)
        return out


@pytest.fixture
def pddlgym_scratch(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """pddlgym writes two temp files per instantiation to /dev/shm and never deletes them:
    point it at pytest's temp dir instead."""
    sys.modules.setdefault("gym_notices", None)
    import pddlgym.spaces

    shm = tmp_path / "shm"
    shm.mkdir()
    monkeypatch.setattr(pddlgym.spaces, "TMP_PDDL_DIR", str(shm))
    return tmp_path


@pytest.mark.parametrize(("domain_file", "problem_file"), _cases())
def test_random_walk_agrees(domain_file: Path, problem_file: Path, pddlgym_scratch: Path) -> None:
    task = ground(read_pddl(domain_file, problem_file))
    up = UpOracle(read_pddl(domain_file, problem_file).problem)
    gym = GymOracle(domain_file, problem_file, pddlgym_scratch)
    rng = np.random.default_rng(SEED)
    repeated = {a.name for a in task.actions if _repeats_an_argument(a)}

    state, up_state, gym_state = task.init, up.init(), gym.start
    restarts = 0
    for _ in range(WALK_STATES):
        atoms = task.state_atoms(state)
        assert up.atoms(up_state) == atoms
        assert gym.atoms(gym_state) == atoms
        assert up.is_goal(up_state) == task.is_goal(state)

        ours = {task.actions[i].name: task.successor(state, i) for i in task.applicable(state)}
        up_next = up.successors(up_state)
        assert set(ours) == set(up_next)
        gym_next = gym.successors(gym_state)
        assert set(ours) - repeated == set(gym_next)
        for name, nxt in ours.items():
            assert task.state_atoms(nxt) == up.atoms(up_next[name]), name
            if name in gym_next:
                assert task.state_atoms(nxt) == gym.atoms(gym_next[name]), name

        if not ours:  # dead end: restart the walk
            state, up_state, gym_state = task.init, up.init(), gym.start
            restarts += 1
            continue
        name = sorted(ours)[int(rng.integers(len(ours)))]
        state, up_state = ours[name], up_next[name]
        gym_state = gym_next[name] if name in gym_next else gym.state_of(task.state_atoms(state))
    assert restarts < WALK_STATES // 2, "the walk kept hitting dead ends"
