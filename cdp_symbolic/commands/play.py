"""``cdp play DOMAIN_DIR --goal G --method cdp``: one episode, turn by turn."""

from __future__ import annotations

import argparse
import sys

from cdp_symbolic.commands.output import console, print_json, table


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("domain_dir")
    p.add_argument("--goal", help="the human's true goal (collaborative; default: the first)")
    p.add_argument("--method", default="cdp")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--trial", type=int, default=0)
    p.add_argument("--epsilon", type=float, default=0.0)
    from cdp_symbolic.commands.evaluate import add_switching

    add_switching(p)
    p.add_argument("--specs")
    p.add_argument("--gif", help="hide-and-seek: also write an animated GIF here")
    p.add_argument("--json", action="store_true", help="print the trace as JSON")


def run(args: argparse.Namespace) -> int:
    from cdp_symbolic.scenarios.registry import detect

    return detect(args.domain_dir).play(args)


def play_collaborative(args: argparse.Namespace) -> int:
    """A cooking domain folder: episode ``--trial`` of ``--goal`` with ``--method``."""
    from cdp_symbolic.baselines.registry import METHODS, resolve
    from cdp_symbolic.commands.evaluate import switching_options
    from cdp_symbolic.compiler.pipeline import load
    from cdp_symbolic.errors import CdpInputError, suggest
    from cdp_symbolic.evaluation.metrics import episode_metrics
    from cdp_symbolic.evaluation.options import EvalOptions
    from cdp_symbolic.evaluation.runner import Job, run_here

    args.method, notice = resolve(args.method)
    if notice:
        sys.stderr.write(notice + "\n")
    if args.method not in METHODS:
        raise CdpInputError(
            f"unknown method {args.method!r}",
            path="--method",
            hint=suggest(args.method, list(METHODS)),
        )
    dom = load(args.domain_dir, args.specs, max_ground_actions=args.max_ground_actions)
    goal = args.goal or dom.bank.names[0]
    if goal not in dom.bank.names:
        raise CdpInputError(
            f"unknown goal {goal!r}", path="--goal", hint=suggest(goal, dom.bank.names)
        )
    (ep,) = run_here(
        dom.task,
        dom.bank,
        [Job(args.method, dom.bank.index(goal), args.trial)],
        args.seed,
        EvalOptions.from_mapping({"epsilon": args.epsilon, **switching_options(args)}),
    )
    if args.json:
        print_json(ep.to_json())
        return 0
    out = console()
    for w in ep.switches:
        out.print(
            f"the human switched from {w.previous} to [bold]{w.goal}[/bold] before "
            f"turn {w.t} (its turn {w.human_turn})"
        )
    out.print(
        f"[bold]{ep.goal}[/bold] ({ep.goal_steps} steps) with [bold]{args.method}[/bold]: "
        f"{METHODS[args.method].description}"
    )
    rows = []
    for t in ep.turns:
        top = ", ".join(f"{'*' if g == ep.goal else ''}{g} {p:.2f}" for g, p in t.top3)
        shown = list(t.considered[:4])
        if t.step is not None and all(s != t.step for s, _ in shown):
            # the step taken is always shown (a tie rule or a non-cost rule chose it)
            shown = shown[:3] + [c for c in t.considered if c[0] == t.step][:1]
        considered = "; ".join(f"{'>' if s == t.step else ''}{s} {v:.3g}" for s, v in shown)
        rows.append([t.t, t.agent, t.step or "(pass)", top, considered])
    out.print(
        table(
            None,
            [
                "t",
                "agent",
                "step",
                "belief top 3 (* = true goal)",
                "robot considered (best cost first; > = taken)",
            ],
            rows,
        )
    )
    m = episode_metrics(ep)
    out.print(", ".join(f"{k} {v:g}" for k, v in m.items()))
    return 0
