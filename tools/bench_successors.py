"""Time successor generation: cdp_symbolic's bitmask task vs pddlgym vs unified-planning.

    python tools/bench_successors.py [--domain DIR] [--states N] [--seed S]

One seeded random walk (restarting from init at dead ends) is drawn on our engine
and replayed on all three. Only successor generation is timed, state by state: the
applicable set plus every successor state (ours: ``task.applicable`` + ``successor``;
pddlgym: ``all_ground_literals`` + ``get_successor_state``; UP: the
``SequentialSimulator``'s ``get_applicable_actions`` + ``apply``). Grounding and each
engine's one-off set-up (UP's and pddlgym's first call ground the task) are done before
the clock starts. Prints one JSON object to stdout.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from cdp_symbolic.grounding import ground
from cdp_symbolic.pddl import load_domain

REPO = Path(__file__).resolve().parents[1]


def walk(task: Any, states: int, seed: int) -> list[tuple[int, str | None]]:
    """``(state, name of the action taken from it or None at a dead end)``, ``states`` long."""
    rng = np.random.default_rng(seed)
    out: list[tuple[int, str | None]] = []
    state = task.init
    while len(out) < states:
        applicable = task.applicable(state)
        if not applicable:
            out.append((state, None))
            state = task.init
            continue
        names = sorted(task.actions[i].name for i in applicable)
        name = names[int(rng.integers(len(names)))]
        out.append((state, name))
        state = task.successor(state, task.action_index(name))
    return out


def timed(states: list[Any], successors: Callable[[Any], int]) -> tuple[float, int]:
    """Total seconds and successors generated over ``states``."""
    total, count = 0.0, 0
    for state in states:
        t0 = time.perf_counter()
        count += successors(state)
        total += time.perf_counter() - t0
    return total, count


def bench_ours(task: Any, path: list[tuple[int, str | None]]) -> tuple[float, int]:
    def successors(state: int) -> int:
        return len([task.successor(state, i) for i in task.applicable(state)])

    return timed([s for s, _ in path], successors)


def bench_up(problem: Any, path: list[tuple[int, str | None]]) -> tuple[float, int]:
    from unified_planning.shortcuts import SequentialSimulator

    sim = SequentialSimulator(problem)
    state = sim.get_initial_state()
    states = []
    for _, taken in path:  # replay the walk (untimed); this also grounds UP's task
        states.append(state)
        moves = {
            f"({a.name}{''.join(' ' + p.object().name for p in ps)})": (a, ps)
            for a, ps in sim.get_applicable_actions(state)
        }
        state = sim.get_initial_state() if taken is None else sim.apply(state, *moves[taken])

    def successors(st: Any) -> int:
        return len([sim.apply(st, a, ps) for a, ps in sim.get_applicable_actions(st)])

    return timed(states, successors)


def bench_pddlgym(
    domain: Path, problem: Path, task: Any, path: list[tuple[int, str | None]]
) -> tuple[float, int]:
    sys.modules.setdefault("gym_notices", None)  # no gym notices on stdout
    import pddlgym.spaces

    shm = pddlgym.spaces.TMP_PDDL_DIR
    try:
        with tempfile.TemporaryDirectory() as scratch:
            # pddlgym leaves its instantiator's temp files in /dev/shm; keep them in scratch
            pddlgym.spaces.TMP_PDDL_DIR = scratch
            return _bench_pddlgym_in(Path(scratch), domain, problem, task, path)
    finally:
        pddlgym.spaces.TMP_PDDL_DIR = shm


def _bench_pddlgym_in(
    scratch: Path, domain: Path, problem: Path, task: Any, path: list[tuple[int, str | None]]
) -> tuple[float, int]:
    from pddlgym.core import PDDLEnv, get_successor_state

    problems = scratch / "problems"  # pddlgym wants a folder of problem files
    problems.mkdir()
    shutil.copy(problem, problems / problem.name)
    env = PDDLEnv(str(domain), str(problems), operators_as_actions=True, dynamic_action_space=True)
    env.fix_problem_index(0)
    start, _ = env.reset()
    objects = {o.name.lower(): o for o in start.objects}
    preds = {n.lower(): p for n, p in env.domain.predicates.items()}

    def as_state(bits: int) -> Any:
        lits = []
        for atom in task.state_atoms(bits):
            head, *args = atom.strip("()").split()
            lits.append(preds[head](*(objects[a] for a in args)))
        return start.with_literals(frozenset(lits))

    states = [as_state(s) for s, _ in path]
    env.action_space.all_ground_literals(states[0])  # one-off: FD's instantiator

    def successors(st: Any) -> int:
        lits = env.action_space.all_ground_literals(st)
        return len([get_successor_state(st, lit, env.domain) for lit in lits])

    return timed(states, successors)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", default=str(REPO / "domains" / "kitchen"))
    parser.add_argument("--states", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    with contextlib.redirect_stdout(sys.stderr):  # stdout carries the JSON only
        model = load_domain(args.domain)
        task = ground(model)
        path = walk(task, args.states, args.seed)
        runs: dict[str, Callable[[], tuple[float, int]]] = {
            "cdp_symbolic": lambda: bench_ours(task, path),
            "pddlgym": lambda: bench_pddlgym(model.domain_path, model.problem_path, task, path),
            "unified_planning": lambda: bench_up(model.problem, path),
        }
        us: dict[str, float | None] = {}
        for name, run in runs.items():
            try:
                sec, count = run()
            except Exception as err:
                if name == "cdp_symbolic":
                    raise
                print(f"{name} failed: {type(err).__name__}: {err}", file=sys.stderr)
                us[name] = None
                continue
            us[name] = round(1e6 * sec / max(count, 1), 3)

    def speedup(other: str) -> float | None:
        theirs, ours = us[other], us["cdp_symbolic"]
        return round(theirs / ours, 1) if theirs is not None and ours else None

    report = {
        "domain": str(args.domain),
        "states": args.states,
        "us_per_successor": us,
        "speedup_vs_pddlgym": speedup("pddlgym"),
        "speedup_vs_up": speedup("unified_planning"),
    }
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
