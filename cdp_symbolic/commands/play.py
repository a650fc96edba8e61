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
    from cdp_symbolic.session import CollabSession

    if args.gif:
        raise CdpInputError(
            "--gif draws hide-and-seek episodes only; this is a collaborative domain",
            path="--gif",
        )
    args.method, notice = resolve(args.method)
    if notice:
        sys.stderr.write(notice + "\n")
    if args.method not in METHODS:
        raise CdpInputError(
            f"unknown method {args.method!r}",
            path="--method",
            hint=suggest(args.method, list(METHODS)) or "choose one of " + ", ".join(METHODS),
        )
    options = EvalOptions.from_mapping({"epsilon": args.epsilon, **switching_options(args)})
    dom = load(args.domain_dir, args.specs, max_ground_actions=args.max_ground_actions)
    goal = args.goal or dom.bank.names[0]
    if goal not in dom.bank.names:
        raise CdpInputError(
            f"unknown goal {goal!r}", path="--goal", hint=suggest(goal, dom.bank.names)
        )
    # the episode cdp eval plays for (goal, trial): a simulated-human session
    session = CollabSession(dom, args.method, options, args.seed, goal, True, args.trial)
    while not session.finished:
        if session.turn == "human":
            session.human_turn()
        else:
            session.robot_turn()
    ep = session.episode()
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
        f"[bold]{ep.goal}[/bold] ({goal_length(dom.bank.goals[dom.bank.index(ep.goal)], ep)})"
        f" with [bold]{args.method}[/bold]: {METHODS[args.method].description}"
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


def goal_length(goal, episode) -> str:
    """The goal's length as played: the steps of the branch the episode resolved and,
    for a goal whose choices differ in length, the range of its branches."""
    from cdp_symbolic.policies.compiled import count_poly

    lengths = count_poly(goal.root, 0)  # length -> linearizations
    lo, hi = min(lengths), max(lengths)
    text = f"{episode.goal_steps} steps"
    if lo != hi:
        text += f" as resolved; its branches take {lo}-{hi}"
    return text
