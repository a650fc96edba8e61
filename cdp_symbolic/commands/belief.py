"""``cdp belief DOMAIN_DIR --history "human:(gather yogurt), robot:(gather glass)"``.

``--hazard h``: the human may switch goal before each of their steps (SPEC §11,
docs/switching.md); the JSON gains ``"hazard"`` only when h > 0, so ``--hazard 0``
prints exactly what no flag prints.

The history comes from ``--history TEXT``, from ``--history-file PATH`` (a regular
file of at most 8 MB; it may span lines), or, with ``--batch``, one history per line
of stdin: the domain is loaded once and each line gets one JSON line on stdout, the
``--json`` object of that history, or ``{"line": N, "error": "<stdin>:N:COL: error:
..."}`` (also written to stderr; the exit code is then 2 once stdin ends). Each line
is answered as soon as it is read, so a program can hold the pipe open.

A compiled domain (``cdp-compile``; ``--build`` if not in ``build/<name>``) loads
without unified-planning (:func:`cdp_symbolic.compiler.pipeline.load`).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import replace
from typing import Any, BinaryIO


def add_arguments(p: argparse.ArgumentParser) -> None:
    from cdp_symbolic.inference.divergence import DIVERGENCES

    p.add_argument("domain_dir")
    given = p.add_mutually_exclusive_group()
    given.add_argument(
        "--history",
        default="",
        help='e.g. "human:(gather yogurt), robot:(gather glass)"; the human moves first',
    )
    given.add_argument(
        "--history-file",
        metavar="PATH",
        help="read the history from a file (for histories too long for the command line)",
    )
    given.add_argument(
        "--batch",
        action="store_true",
        help="one history per line of stdin, one JSON line out per history",
    )
    p.add_argument("--specs")
    p.add_argument(
        "--build",
        metavar="DIR",
        help="the domain's cdp-compile artifacts, used when they match the files "
        "(default: build/<name> beside domains/)",
    )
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
    from cdp_symbolic.inference.history import parse_turns, read_history_file

    if not 0.0 <= args.epsilon < 1.0:
        raise CdpInputError(f"expected 0 <= epsilon < 1, found {args.epsilon}", path="--epsilon")
    # a bad history is reported before the domain is loaded
    if args.history_file is not None:
        turns = parse_turns(read_history_file(args.history_file), args.history_file)
    elif not args.batch:
        turns = parse_turns(args.history, "--history")
    dom = load(
        args.domain_dir, args.specs, max_ground_actions=args.max_ground_actions, build=args.build
    )
    if args.human not in dom.task.agents:
        raise CdpInputError(
            f"unknown agent {args.human!r}; expected one of {list(dom.task.agents)}",
            path="--human",
            hint=suggest(args.human, dom.task.agents),
        )
    if args.batch:
        return _batch(dom, args, sys.stdin.buffer)
    result = belief(dom, turns, args)
    if args.json:
        sys.stdout.write(json.dumps(result, indent=2, ensure_ascii=False, allow_nan=False) + "\n")
    else:
        _show(result, len(dom.bank), args)
    return 0


def belief(dom: Any, turns: list[Any], args: argparse.Namespace) -> dict[str, Any]:
    """The ``--json`` object after ``turns`` (located turns: an illegal step is
    reported at its own ``path:line:col``)."""
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.inference import Tracker, decisive_steps, default_theta
    from cdp_symbolic.inference.cdp import History, score

    tr = Tracker(dom.task, dom.bank, human=args.human, epsilon=args.epsilon, hazard=args.hazard)
    for t in turns:
        try:
            tr.apply(t.turn.agent, t.turn.step)
        except CdpInputError as err:  # the tracker names the step; we say where it is
            raise replace(err, path=t.path, line=t.line, col=t.col) from None
    bank, b = dom.bank, tr.belief
    alive = [i for i in range(len(bank)) if b[i] > 0]
    h = tr.human_done
    m = score(bank, tr.done, b, args.divergence, History.CONDITIONED, args.weighted, h)
    m_agnostic = score(bank, tr.done, None, args.divergence, History.AGNOSTIC)
    theta = args.theta if args.theta is not None else default_theta(args.divergence, len(alive))
    order = sorted(alive, key=lambda i: (-b[i], i))
    names = bank.vocab.steps
    next_steps = {
        bank.names[i]: {
            names[s]: p for s, p in sorted(bank.goals[i].distribution(tr.done, h).items())
        }
        for i in order
    }
    decisive = decisive_steps(bank, tr.done, order, limit=8, human=h)
    return {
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


def _batch(dom: Any, args: argparse.Namespace, stdin: BinaryIO) -> int:
    """One history per line of ``stdin``; one JSON line per history, flushed at once."""
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.inference.history import MAX_HISTORY_BYTES, decode, parse_turns

    failed = 0
    for n, data in enumerate(_lines(stdin, MAX_HISTORY_BYTES), start=1):
        try:
            if data is None:
                raise CdpInputError(
                    f"line too long: over the {MAX_HISTORY_BYTES:,}-byte limit of a history",
                    "<stdin>",
                    n,
                )
            turns = parse_turns(decode(data, "<stdin>", n), "<stdin>", n)
            out: dict[str, Any] = belief(dom, turns, args)
        except CdpInputError as err:
            failed += 1
            out = {"line": n, "error": err.render()}
            sys.stderr.write(err.render() + "\n")
            sys.stderr.flush()
        try:
            sys.stdout.write(json.dumps(out, ensure_ascii=False, allow_nan=False) + "\n")
            sys.stdout.flush()
        except BrokenPipeError:  # the reader went away (``| head``): stop, no traceback
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return 1
    return 2 if failed else 0


def _lines(stream: BinaryIO, limit: int):
    """Each line of ``stream`` without its newline, or None for a line over ``limit``
    bytes (read to its end in pieces: memory stays bounded)."""
    while True:
        line = stream.readline(limit + 1)
        if not line:
            return
        if len(line) > limit and not line.endswith(b"\n"):
            while line and not line.endswith(b"\n"):
                line = stream.readline(1 << 20)
            yield None
            continue
        yield line.rstrip(b"\r\n") if line.endswith(b"\n") else line


def _show(result: dict[str, Any], n_goals: int, args: argparse.Namespace) -> None:
    from cdp_symbolic.commands.output import console, table

    out = console()
    alive, bad = result["alive"], result["inconsistent_updates"]
    out.print(
        f"after {len(result['history'])} turns: {alive} of {n_goals} goals alive"
        + (f" ({bad} update(s) had likelihood 0 for every goal; belief kept)" if bad else "")
        + (f"; goal-switching hazard {args.hazard:g} per human step" if args.hazard > 0 else "")
    )
    rows = []
    for name, b in result["belief"].items():
        dist = sorted(result["next_steps"][name].items(), key=lambda t: -t[1])
        rows.append(
            [
                name,
                f"{b:.4f}",
                ", ".join(f"{s} {p:.2f}" for s, p in dist[:4]) + (" ..." if len(dist) > 4 else ""),
            ]
        )
    out.print(table("posterior", ["goal", "b(g|H)", "next steps pi_g(s|D)"], rows))
    verdict = "a CDP" if result["is_cdp"] else "not a CDP"
    out.print(
        f"M(s,H) = {result['M']:.4f} ({args.divergence}, over the live goals); "
        f"theta = {result['theta']:.4g}: {verdict}. "
        f"History-agnostic M(s,{{}}) = {result['M_history_agnostic']:.4f}"
    )
    if result["decisive_steps"]:
        out.print(
            table(
                "decisive next steps (taken by some live goals, not others)",
                ["step", "goals that would take it"],
                [[d["step"], ", ".join(d["goals"])] for d in result["decisive_steps"]],
            )
        )
