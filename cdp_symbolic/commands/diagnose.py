"""``cdp diagnose DOMAIN_DIR [--json] [--out DIR] [--goals a,b,...]``: how ambiguous the goals are.

Exact worst-case distinctiveness per pair (with a witness prefix), the expected
identification time of each goal by a passive observer, and the steps that give each
goal away (SPEC §11; definitions in ``docs/diagnose.md``). Past ``--max-states`` the
command falls back to Monte Carlo (``--samples``, ``--seed``) unless ``--exact-only``;
``--robot METHOD`` adds E[T_id] measured in simulation with that robot.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from cdp_symbolic.commands.diagnose_report import markdown, print_report, ratio_chart, wcd_heatmap
from cdp_symbolic.commands.output import print_json, progress_bar

#: Above this many (estimated) done-sets the pass draws a progress bar on stderr.
PROGRESS_FROM = 200_000


def add_arguments(p: argparse.ArgumentParser) -> None:
    from cdp_symbolic.inference.distinct import MAX_STATES
    from cdp_symbolic.inference.distinct_mc import SAMPLES

    p.add_argument("domain_dir")
    p.add_argument("--specs")
    p.add_argument(
        "--goals",
        help="comma-separated goal names: the observer's candidates (default: every goal)",
    )
    p.add_argument("--top", type=int, default=5, help="ambiguous pairs to list (default: 5)")
    p.add_argument(
        "--max-states",
        type=int,
        default=MAX_STATES,
        help=f"past this many (D, L) states, fall back to Monte Carlo (default: {MAX_STATES:,})",
    )
    p.add_argument(
        "--exact-only",
        action="store_true",
        help="refuse (exit 2) past --max-states instead of falling back",
    )
    p.add_argument(
        "--samples",
        type=int,
        default=SAMPLES,
        help=f"Monte Carlo: linearizations per goal (default: {SAMPLES:,})",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of the Monte Carlo samples and of the --robot episodes",
    )
    p.add_argument(
        "--robot",
        help="also measure E[T_id] in simulation with this robot method (a `cdp eval` method name)",
    )
    p.add_argument("--trials", type=int, default=3, help="--robot: episodes per goal (default: 3)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--out", help="write diagnose.json, diagnose.md and two PNGs here")


def run(args: argparse.Namespace) -> int:
    from cdp_symbolic.compiler.pipeline import load
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.inference.distinct import (
        StateLimitError,
        distinctiveness,
        estimate_states,
    )

    robot = _check_robot(args.robot)
    if args.max_states < 1:
        raise CdpInputError(
            f"expected a positive number, found {args.max_states}", path="--max-states"
        )
    if args.top < 0:
        raise CdpInputError(f"expected a count >= 0, found {args.top}", path="--top")
    dom = load(args.domain_dir, args.specs, max_ground_actions=args.max_ground_actions)
    bank = dom.bank
    goals = _parse_goals(args.goals, bank.names)
    t0 = time.perf_counter()
    try:
        if estimate_states(bank, goals) >= PROGRESS_FROM:
            with progress_bar() as bar:
                res = distinctiveness(bank, goals, args.max_states, bar)
        else:
            res = distinctiveness(bank, goals, args.max_states)
        data = to_json(res, args.top)
    except StateLimitError:
        if args.exact_only:
            raise
        data = _monte_carlo(bank, goals, args)
    seconds = time.perf_counter() - t0
    if robot is not None:
        data["with_robot"] = with_robot(dom, goals, data, robot, args.trials, args.seed)
    if args.out is not None:
        from cdp_symbolic.artifacts import dumps, write_dir_atomic

        write_dir_atomic(
            Path(args.out),
            {
                "diagnose.json": dumps(data),
                "diagnose.md": markdown(data, dom.name),
                "wcd_heatmap.png": wcd_heatmap(data, dom.name),
                "id_ratio.png": ratio_chart(data, dom.name),
            },
        )
    if args.json:
        print_json(data)
        return 0
    print_report(data, dom.name, seconds, args.out)
    return 0


def _check_robot(name: str | None) -> str | None:
    """The registry name of ``--robot`` (an old alias gives a notice on stderr)."""
    if name is None:
        return None
    import sys

    from cdp_symbolic.baselines.registry import METHODS, resolve
    from cdp_symbolic.errors import CdpInputError, suggest

    name, notice = resolve(name)
    if notice:
        sys.stderr.write(notice + "\n")
    if name not in METHODS:
        raise CdpInputError(
            f"unknown method {name!r}", path="--robot", hint=suggest(name, list(METHODS))
        )
    return name


def _monte_carlo(bank: Any, goals: list[int], args: argparse.Namespace) -> dict[str, Any]:
    import numpy as np

    from cdp_symbolic.inference.distinct_mc import sampled_distinctiveness

    rng = np.random.default_rng(np.random.SeedSequence([args.seed]))
    res = sampled_distinctiveness(bank, rng, goals, args.samples)
    data = mc_json(res, args.top)
    data["seed"] = args.seed
    data["state_limit"] = args.max_states
    return data


def with_robot(
    dom: Any, goals: list[int], data: dict[str, Any], method: str, trials: int, seed: int
) -> dict[str, Any]:
    """E[T_id] in simulated episodes with ``method``, beside the passive value.

    T_id of an episode: the human steps until the exact belief, replayed through
    ``Tracker``, is positive for the true goal alone among the candidates (``--goals``),
    or the human's step count at the end if that never happens.
    """
    import numpy as np

    from cdp_symbolic.evaluation.runner import plan_jobs, run_here
    from cdp_symbolic.inference.tracker import Tracker

    bank = dom.bank
    cand = np.array(goals, dtype=int)
    episodes = run_here(dom.task, bank, plan_jobs([method], len(bank), trials, goals), seed)
    per_goal: dict[str, dict[str, Any]] = {}
    for g in goals:
        name = bank.names[g]
        times, humans = [], []
        for ep in (e for e in episodes if e.goal == name):
            tr = Tracker(dom.task, bank)
            t_id, h = (0 if len(cand) == 1 else None), 0
            for h, (_, belief) in enumerate(
                tr.human_beliefs((t.agent, t.step) for t in ep.turns), 1
            ):
                if t_id is None and (belief[cand] > 0).sum() == 1 and belief[g] > 0:
                    t_id = h
            times.append(h if t_id is None else t_id)
            humans.append(h)
        arr = np.array(times, dtype=float)
        se = float(arr.std(ddof=1)) / np.sqrt(len(arr)) if len(arr) > 1 else 0.0
        passive = data["expected_id_steps"][name]
        per_goal[name] = {
            "passive": passive,
            "simulated": round(float(arr.mean()), 6),
            "se": round(se, 6),
            "difference": round(float(arr.mean()) - passive, 6),
            "t_id": times,
            "human_steps": humans,
        }
    return {
        "method": method,
        "trials": trials,
        "seed": seed,
        "passive_method": data["method"],
        "goals": per_goal,
    }


def _parse_goals(text: str | None, names: tuple[str, ...]) -> list[int]:
    from cdp_symbolic.commands.args import parse_names

    picked = parse_names(text, names, "--goals", "goal", names)
    return [names.index(g) for g in picked]


def to_json(res: Any, top: int) -> dict[str, Any]:
    """The ``--json`` object: floats rounded from the exact values, which sit under "exact"."""
    names = list(res.goals)
    ident = res.identification

    def r(x: Any) -> float:
        return round(float(x), 6)

    def pair(a: int, b: int) -> str:
        return f"{names[a]}|{names[b]}"

    return {
        "method": "exact",
        "goals": names,
        "wcd": [list(row) for row in res.wcd],
        "wcd_max": res.wcd_max,
        "witness": {pair(a, b): list(w) for (a, b), w in sorted(res.witness.items())},
        "expected_id_steps": {g.name: r(g.expected_id_steps) for g in ident},
        "p_identified_before_end": {g.name: r(g.p_identified_before_end) for g in ident},
        "revealing_steps": {g.name: {s: r(p) for s, p in g.revealing.items()} for g in ident},
        "length": {g.name: r(g.expected_length) for g in ident},
        "id_ratio": {g.name: r(g.ratio) for g in ident},
        "most_ambiguous": _most_ambiguous(res, names, top),
        "never_identified_early": [g.name for g in ident if g.p_identified_before_end == 0],
        "exact": {
            "expected_id_steps": {g.name: str(g.expected_id_steps) for g in ident},
            "p_identified_before_end": {g.name: str(g.p_identified_before_end) for g in ident},
        },
        "states": res.states,
        "state_bound": res.state_bound,
    }


def mc_json(res: Any, top: int) -> dict[str, Any]:
    """The ``--json`` object of the Monte Carlo fallback: the same keys (point estimates),
    "method": "monte-carlo", "samples", the 95 % intervals under "ci"; the wcd entries
    are lower bounds."""
    names = list(res.goals)
    ident = res.identification

    def r(x: Any) -> float:
        return round(float(x), 6)

    def ci(iv: Any) -> list[float]:
        return [r(iv.low), r(iv.high)]

    return {
        "method": "monte-carlo",
        "samples": res.samples,
        "goals": names,
        "wcd": [list(row) for row in res.wcd],
        "wcd_max": res.wcd_max,
        "wcd_is_lower_bound": True,
        "witness": {f"{names[a]}|{names[b]}": list(w) for (a, b), w in sorted(res.witness.items())},
        "expected_id_steps": {g.name: r(g.expected_id_steps.mean) for g in ident},
        "p_identified_before_end": {g.name: r(g.p_identified_before_end.mean) for g in ident},
        "revealing_steps": {g.name: {s: r(p.mean) for s, p in g.revealing.items()} for g in ident},
        "length": {g.name: r(g.expected_length) for g in ident},
        "id_ratio": {g.name: r(g.ratio) for g in ident},
        "most_ambiguous": _most_ambiguous(res, names, top),
        "never_identified_early": [g.name for g in ident if g.p_identified_before_end.mean == 0],
        "ci": {
            "level": 0.95,
            "expected_id_steps": {g.name: ci(g.expected_id_steps) for g in ident},
            "p_identified_before_end": {g.name: ci(g.p_identified_before_end) for g in ident},
            "revealing_steps": {g.name: {s: ci(p) for s, p in g.revealing.items()} for g in ident},
        },
    }


def _most_ambiguous(res: Any, names: list[str], top: int) -> list[dict[str, Any]]:
    """The ``top`` pairs with the largest wcd, each with its witness prefix."""
    return [
        {"goals": [names[a], names[b]], "wcd": res.wcd[a][b], "witness": list(res.witness[(a, b)])}
        for a, b in res.most_ambiguous(top)
    ]
