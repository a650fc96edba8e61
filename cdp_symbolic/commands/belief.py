"""``cdp belief DOMAIN_DIR --history "human:(gather yogurt), robot:(gather glass)"``.

``--hazard h``: the human may switch goal before each of their steps (SPEC §11,
docs/switching.md); the JSON gains ``"hazard"`` only when h > 0, so ``--hazard 0``
prints exactly what no flag prints.
"""

from __future__ import annotations

import argparse

from cdp_symbolic.commands.output import console, print_json, table


def add_arguments(p: argparse.ArgumentParser) -> None:
    from cdp_symbolic.inference.divergence import DIVERGENCES

    p.add_argument("domain_dir")
    p.add_argument(
        "--history",
        default="",
        help='e.g. "human:(gather yogurt), robot:(gather glass)"; the human moves first',
    )
    p.add_argument("--specs")
    p.add_argument("--human", default="human", help="the agent whose steps are evidence")
    p.add_argument("--epsilon", type=float, default=0.0, help="noise mixed into the human model")
    p.add_argument(
        "--hazard",
        type=float,
        default=0.0,
        help="probability that the human switches goal before each of their steps "
        "(default 0: one goal throughout)",
    )
    p.add_argument("--divergence", choices=sorted(DIVERGENCES), default="tv")
    p.add_argument(
        "--theta",
        type=float,
        help="CDP threshold (default: half the largest M over the live goals)",
    )
    p.add_argument("--weighted", action="store_true", help="weight each pair by b_i b_j")
    p.add_argument("--json", action="store_true")


def run(args: argparse.Namespace) -> int:
    from cdp_symbolic.compiler.pipeline import load
    from cdp_symbolic.errors import CdpInputError, suggest
    from cdp_symbolic.inference import Tracker, decisive_steps, default_theta, parse_history
    from cdp_symbolic.inference.cdp import History, score

    if not 0.0 <= args.epsilon < 1.0:
        raise CdpInputError(f"expected 0 <= epsilon < 1, found {args.epsilon}", path="--epsilon")
    dom = load(args.domain_dir, args.specs, max_ground_actions=args.max_ground_actions)
    if args.human not in dom.task.agents:
        raise CdpInputError(
            f"unknown agent {args.human!r}; expected one of {list(dom.task.agents)}",
            path="--human",
            hint=suggest(args.human, dom.task.agents),
        )
    tr = Tracker(dom.task, dom.bank, human=args.human, epsilon=args.epsilon, hazard=args.hazard)
    tr.replay(parse_history(args.history))
    bank, b = dom.bank, tr.belief
    alive = [i for i in range(len(bank)) if b[i] > 0]
    m = score(bank, tr.done, b, args.divergence, History.CONDITIONED, args.weighted)
    m_agnostic = score(bank, tr.done, None, args.divergence, History.AGNOSTIC)
    theta = args.theta if args.theta is not None else default_theta(args.divergence, len(alive))
    order = sorted(alive, key=lambda i: (-b[i], i))
    names = bank.vocab.steps
    next_steps = {
        bank.names[i]: {names[s]: p for s, p in sorted(bank.goals[i].distribution(tr.done).items())}
        for i in order
    }
    decisive = decisive_steps(bank, tr.done, order, limit=8)
    result = {
        "history": [str(t) for t in tr.history],
        "belief": {bank.names[i]: float(b[i]) for i in order},
        "next_steps": next_steps,
        "M": m,
        "M_history_agnostic": m_agnostic,
        "divergence": args.divergence,
        "theta": theta,
        "is_cdp": m > theta,
        "alive": len(alive),
        "inconsistent_updates": tr.inconsistent,
        **({"hazard": args.hazard} if args.hazard > 0 else {}),
        "decisive_steps": [
            {"step": d.step, "goals": list(d.goals), "probs": list(d.probs)} for d in decisive
        ],
    }
    if args.json:
        print_json(result)
        return 0
    out = console()
    out.print(
        f"after {len(tr.history)} turns: {len(alive)} of {len(bank)} goals alive"
        + (
            f" ({tr.inconsistent} update(s) had likelihood 0 for every goal; belief kept)"
            if tr.inconsistent
            else ""
        )
        + (f"; goal-switching hazard {args.hazard:g} per human step" if args.hazard > 0 else "")
    )
    rows = []
    for i in order:
        dist = sorted(next_steps[bank.names[i]].items(), key=lambda t: -t[1])
        rows.append(
            [
                bank.names[i],
                f"{b[i]:.4f}",
                ", ".join(f"{s} {p:.2f}" for s, p in dist[:4]) + (" ..." if len(dist) > 4 else ""),
            ]
        )
    out.print(table("posterior", ["goal", "b(g|H)", "next steps pi_g(s|D)"], rows))
    verdict = "a CDP" if result["is_cdp"] else "not a CDP"
    out.print(
        f"M(s,H) = {m:.4f} ({args.divergence}, over the live goals); theta = {theta:.4g}: "
        f"{verdict}. History-agnostic M(s,{{}}) = {m_agnostic:.4f}"
    )
    if decisive:
        out.print(
            table(
                "decisive next steps (taken by some live goals, not others)",
                ["step", "goals that would take it"],
                [[d.step, ", ".join(d.goals)] for d in decisive],
            )
        )
    return 0
