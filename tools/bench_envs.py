"""Env steps per second: cdp_symbolic.envs against pddlgym's PDDLEnv, same kitchen PDDL.

    python tools/bench_envs.py [--domain DIR] [--steps N] [--seed S]

Each env takes ``--steps`` masked random steps (a reset whenever an episode ends), and
the clock covers everything an agent loop pays per step: reading the valid actions
(ours: the observation's ``action_mask``; pddlgym: ``action_space.sample(obs)``, which
grounds the valid literals of the state) and ``step``. Ours:

* ``collab_env``: :class:`CollabEnv` (PettingZoo AEC), one turn per step, with the
  exact belief, M(s, H) and the CDP flag computed into the infos every turn;
* ``robot_seat``: :class:`RobotSeatEnv` (Gymnasium), the robot's turn and the
  simulated human's reply per step;
* pddlgym: ``PDDLEnv(operators_as_actions=True, dynamic_action_space=True)`` on the
  same domain and problem files (it has no agents, belief or goals: just the PDDL).

Loading and grounding are done before the clock starts. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def bench_collab(domain: Any, steps: int, seed: int) -> tuple[float, int]:
    from cdp_symbolic.envs import CollabEnv

    env = CollabEnv(domain=domain, goal="random")
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    done = episodes = 0
    t0 = time.perf_counter()
    while done < steps:
        obs, _, term, trunc, _ = env.last()
        if term or trunc:
            env.reset()
            episodes += 1
            continue
        env.step(int(rng.choice(np.flatnonzero(obs["action_mask"]))))
        done += 1
    return time.perf_counter() - t0, episodes


def bench_seat(domain: Any, steps: int, seed: int) -> tuple[float, int]:
    from cdp_symbolic.envs import RobotSeatEnv

    env = RobotSeatEnv(domain=domain)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    episodes = 0
    t0 = time.perf_counter()
    for _ in range(steps):
        obs, _, term, trunc, _ = env.step(int(rng.choice(np.flatnonzero(obs["action_mask"]))))
        if term or trunc:
            obs, _ = env.reset()
            episodes += 1
    return time.perf_counter() - t0, episodes


def bench_pddlgym(domain: Path, problem: Path, steps: int, seed: int) -> tuple[float, int]:
    sys.modules.setdefault("gym_notices", None)  # no gym notices on stdout
    import pddlgym.spaces
    from pddlgym.core import PDDLEnv

    shm = pddlgym.spaces.TMP_PDDL_DIR
    try:
        with tempfile.TemporaryDirectory() as scratch:
            # pddlgym leaves its instantiator's temp files in /dev/shm; keep them in scratch
            pddlgym.spaces.TMP_PDDL_DIR = scratch
            problems = Path(scratch) / "problems"  # pddlgym wants a folder of problems
            problems.mkdir()
            shutil.copy(problem, problems / problem.name)
            env = PDDLEnv(
                str(domain), str(problems), operators_as_actions=True, dynamic_action_space=True
            )
            env.fix_problem_index(0)
            env.seed(seed)
            env.action_space.seed(seed)
            obs, _ = env.reset()
            env.action_space.all_ground_literals(obs)  # one-off: FD's instantiator
            episodes = 0
            t0 = time.perf_counter()
            for _ in range(steps):
                if not env.action_space.all_ground_literals(obs):
                    obs, _ = env.reset()
                    episodes += 1
                    continue
                obs, _, done, *_ = env.step(env.action_space.sample(obs))
                if done:
                    obs, _ = env.reset()
                    episodes += 1
            return time.perf_counter() - t0, episodes
    finally:
        pddlgym.spaces.TMP_PDDL_DIR = shm


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", default=str(REPO / "domains" / "kitchen"))
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if not 1 <= args.steps <= 1_000_000:
        parser.error(f"expected 1 <= --steps <= 1000000, found {args.steps}")

    with contextlib.redirect_stdout(sys.stderr):  # stdout carries the JSON only
        from cdp_symbolic.compiler.pipeline import load

        dom = load(args.domain, parse_up=False)
        model = dom.model
        rates: dict[str, float | None] = {}
        episodes: dict[str, int | None] = {}
        for name, run in (
            ("collab_env", lambda: bench_collab(dom, args.steps, args.seed)),
            ("robot_seat", lambda: bench_seat(dom, args.steps, args.seed)),
            (
                "pddlgym",
                lambda: bench_pddlgym(model.domain_path, model.problem_path, args.steps, args.seed),
            ),
        ):
            try:
                sec, eps = run()
            except Exception as err:
                if name != "pddlgym":
                    raise
                print(f"{name} failed: {type(err).__name__}: {err}", file=sys.stderr)
                rates[name], episodes[name] = None, None
                continue
            rates[name], episodes[name] = round(args.steps / sec, 1), eps

    def ratio(ours: str) -> float | None:
        theirs = rates["pddlgym"]
        return round(rates[ours] / theirs, 1) if theirs and rates[ours] else None

    print(
        json.dumps(
            {
                "domain": str(args.domain),
                "steps": args.steps,
                "seed": args.seed,
                "steps_per_second": rates,
                "episodes_ended": episodes,
                "collab_env_vs_pddlgym": ratio("collab_env"),
                "robot_seat_vs_pddlgym": ratio("robot_seat"),
                "note": "robot_seat steps are two turns (the robot's and the human's reply)",
            }
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
