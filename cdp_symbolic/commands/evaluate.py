"""``cdp eval DOMAIN_DIR --methods m1,m2 --trials T --seed S --out DIR [--workers N]``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from cdp_symbolic.commands.args import parse_names
from cdp_symbolic.commands.output import console, progress_bar

if TYPE_CHECKING:
    from cdp_symbolic.planning.tree import TreeConfig

MAIN = ("cdp", "igm-best-leaf", "igm-original", "vanilla-cdp", "recursive-bayes", "bd-original")
ABLATION = ("cdp", "generality-only", "similarity-only")
TIME_ABLATION = ("cdp", "vanilla-cdp")
PANELS = ("first_correct", "last_incorrect", "extra_steps", "pct_correct")
# no --methods: the paper's four (ours, its baselines, its time ablation) with the floor
# and ceiling; the rest (the other baselines, the ablations, expectimax) are opt-in
DEFAULT_METHODS = ("cdp", "igm-original", "vanilla-cdp", "bd-original", "passive", "oracle")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("domain_dir")
    p.add_argument(
        "--methods",
        default=None,
        help="comma-separated method names (default: on a task domain the paper's "
        f"{', '.join(DEFAULT_METHODS)}; on a hide-and-seek map cdp, random-explore, "
        "min-distance)",
    )
    p.add_argument("--trials", type=int, default=3, help="trials per goal (collaborative)")
    p.add_argument("--episodes", type=int, default=20, help="episodes per map (hide-and-seek)")
    p.add_argument("--goals", default=None, help="comma-separated goal names (default: all)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--epsilon", type=float, default=0.0, help="simulated human noise")
    p.add_argument(
        "--human-model",
        choices=["mixture", "map", "sampled", "ngram"],
        help="override the tree's human expansion",
    )
    p.add_argument(
        "--informativeness",
        choices=["similarity", "change"],
        default="similarity",
        help="Eq. 11's second term: minimise l2 (1 - cos) (similarity) or l2 cos (change)",
    )
    p.add_argument(
        "--g-scale",
        choices=["probability", "per-step", "goals"],
        default="probability",
        help="G(F): the product of next-step probabilities, its geometric mean "
        "per step, or the belief mass of the goals compatible with F",
    )
    p.add_argument(
        "--ties",
        choices=["order", "random"],
        default="order",
        help="equal-cost robot moves: candidate order, or a seeded draw",
    )
    p.add_argument(
        "--width",
        choices=["belief", "ngram", "full"],
        default="belief",
        help="robot candidates: each method's top-B by the belief mixture, "
        "top-B by the n-gram model, or every applicable action",
    )
    p.add_argument(
        "--lambda1",
        type=float,
        default=None,
        help="override l1 of ours (default: each method's own)",
    )
    p.add_argument(
        "--lambda2",
        type=float,
        default=None,
        help="override l2 of ours (default: each method's own)",
    )
    add_switching(p)
    p.add_argument("--specs")
    p.add_argument(
        "--belief",
        metavar="MODEL",
        help="a trained goal predictor (cdp train) in place of the exact belief "
        "b(.|H); 'bayes' is the exact one through the same interface",
    )


def add_switching(p: argparse.ArgumentParser) -> None:
    """The goal-switching options of ``cdp eval`` and ``cdp play`` (docs/switching.md)."""
    p.add_argument(
        "--switch-prob",
        type=float,
        default=0.0,
        help="the simulated human switches goal with this probability at each of "
        "its turns (to another goal it can still complete)",
    )
    p.add_argument(
        "--switch-at",
        type=int,
        default=None,
        metavar="K",
        help="the simulated human switches goal at its K-th turn",
    )
    p.add_argument(
        "--max-switches",
        type=int,
        default=1,
        help="at most this many switches per episode (default 1)",
    )
    p.add_argument(
        "--hazard",
        type=float,
        default=None,
        help="the filter's switch probability per human step, for every method "
        "(default: --switch-prob, else 0)",
    )


def switching_options(args: argparse.Namespace) -> dict[str, object]:
    return {
        "hazard": args.hazard,
        "switch_prob": args.switch_prob,
        "switch_at": args.switch_at,
        "max_switches": args.max_switches,
    }


def tree_summary(tree: TreeConfig, human: str | None = None) -> str:
    """One line for results.md: depth, widths, human model, width and tie rules
    (``human``: the method's own account of the human's replies, e.g. expectimax's)."""
    top = tree.robot_top
    reply = human or f"top-{tree.human_top} ({tree.human_model.value})"
    return (
        f"depth {tree.depth}, robot {'all' if top is None else f'top-{top}'} "
        f"({tree.width.value}), human {reply}, ties {tree.ties.value}"
    )


def run(args: argparse.Namespace) -> int:
    from cdp_symbolic.scenarios.registry import detect

    return detect(args.domain_dir).evaluate(args)


def run_collaborative(args: argparse.Namespace) -> int:
    """A cooking domain folder: every goal x trial x method; results, tables, charts."""
    from cdp_symbolic.artifacts import dumps, jsonl, write_dir_atomic
    from cdp_symbolic.baselines.registry import ALIASES, METHODS, resolve
    from cdp_symbolic.compiler.pipeline import load
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.evaluation.options import EvalOptions
    from cdp_symbolic.evaluation.report import bar_chart, markdown, results
    from cdp_symbolic.evaluation.runner import plan_jobs, run_jobs

    methods = parse_names(
        args.methods,
        [*METHODS, *ALIASES],
        "--methods",
        "method",
        DEFAULT_METHODS,
        canonical=lambda m: resolve(m)[0],
    )
    for i, m in enumerate(methods):
        methods[i], notice = resolve(m)
        if notice:
            sys.stderr.write(notice + "\n")
    exact = [m for m in methods if METHODS[m].human is not None]
    if args.human_model and exact:
        sys.stderr.write(
            f"warning: --human-model does not apply to {', '.join(exact)}: expectimax weighs"
            " every human reply exactly\n"
        )
    options = EvalOptions.from_mapping(
        {
            "informativeness": args.informativeness,
            "g_scale": args.g_scale,
            "ties": args.ties,
            "width": args.width,
            "epsilon": args.epsilon,
            "lambda1": args.lambda1,
            "lambda2": args.lambda2,
            "human_model": args.human_model,
            **switching_options(args),
        }
    )
    if args.trials < 1:
        raise CdpInputError(f"expected --trials >= 1, found {args.trials}", path="--trials")
    parse_names(args.goals, None, "--goals", "goal")  # empty or repeated: before loading
    dom = load(args.domain_dir, args.specs, max_ground_actions=args.max_ground_actions)
    goals = None
    if args.goals is not None:
        picked = parse_names(args.goals, dom.bank.names, "--goals", "goal")
        goals = [dom.bank.index(name) for name in picked]
    jobs = plan_jobs(methods, len(dom.bank), args.trials, goals)
    predictor = None
    if args.belief:
        from cdp_symbolic.learning.predictor import load_predictor

        predictor = load_predictor(args.belief, dom)
    with progress_bar() as prog:
        episodes = run_jobs(
            dom.task,
            dom.bank,
            jobs,
            args.seed,
            args.workers,
            options,
            lambda k, n: prog("episodes", k, n),
            predictor,
        )
    config = {
        "domain": dom.name,
        "methods": methods,
        "trials": args.trials,
        "seed": args.seed,
        "epsilon": args.epsilon,
        "human_model": args.human_model or "per method",
        "goals": [dom.bank.names[g] for g in goals] if goals else "all",
        "belief": args.belief or "exact Bayes filter",
        "options": options.to_json(),
        "trees": {
            m: tree_summary(options.tree(METHODS[m].tree), METHODS[m].human) for m in methods
        },
    }
    res = results(episodes, methods, config)
    trace = None
    if any(e.switches for e in episodes):
        from cdp_symbolic.evaluation.switch_plot import belief_around_switch, switch_chart

        trace = belief_around_switch(
            dom.task, dom.bank, episodes, options.filter_hazard, options.epsilon
        )
        res.setdefault("switching", {})["belief_around_switch"] = trace
    files: dict[str, str | bytes] = {
        "results.json": dumps(res),
        "results.md": markdown(res),
        "episodes.jsonl": jsonl(e.to_json() for e in episodes),
    }
    charts = {
        "results.png": (MAIN + ("passive", "oracle"), f"{dom.name}: results"),
        "ablation.png": (ABLATION, f"{dom.name}: cost-function ablation"),
        "time_ablation.png": (TIME_ABLATION, f"{dom.name}: history (time-dependency) ablation"),
    }
    for name, (ms, title) in charts.items():
        ran = [m for m in ms if m in methods]
        # an ablation chart only when an ablation ran (not for ours alone)
        if ran and (name == "results.png" or any(m != "cdp" for m in ran)):
            files[name] = bar_chart(res, ran, PANELS, title)
    if trace:
        title = f"{dom.name}: belief around the switch (filter hazard {options.filter_hazard:g})"
        files["switch_belief.png"] = switch_chart(trace, title)
    write_dir_atomic(Path(args.out), files)
    out = console()
    out.print(markdown(res))
    out.print(f"wrote {', '.join(files)} to {args.out}")
    return 0
