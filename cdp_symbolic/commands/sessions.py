"""``cdp sessions export DB --out DIR`` and ``cdp sessions report DIR --out DIR``.

``export`` turns ``cdp serve``'s database into ``cdp eval``'s ``episodes.jsonl`` (plus
the questionnaire answers and the human steps' likelihood terms); ``report`` writes
``results.json``, ``results.md`` and ``results.png`` from an export, with paired
statistics by participant and the fitted human noise epsilon (docs/live.md). Export
and admin happen here only: the server has no such route.
"""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "action", choices=["export", "report"], help="export a database, or report an export"
    )
    p.add_argument("source", help="export: the sessions database; report: an export folder")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--domain",
        default=None,
        help="export: the domain folder (default: the one the database names)",
    )


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from cdp_symbolic.artifacts import check_output, current_policy, write_dir_atomic
    from cdp_symbolic.commands.output import console
    from cdp_symbolic.errors import CdpInputError

    source = Path(args.source)
    # the source is an input: never written, nor anything around it
    policy = current_policy()
    check_output(
        args.out, type(policy)(policy.command, policy.force, (*policy.protected, source), "--out")
    )
    out = console()
    if args.action == "report":
        from cdp_symbolic.serve.export import report_files

        if args.domain:
            raise CdpInputError("--domain is for export only", path="--domain")
        files = report_files(source)
        write_dir_atomic(Path(args.out), files)
        out.print(files["results.md"])
        out.print(f"wrote {', '.join(files)} to {args.out}")
        return 0
    from cdp_symbolic.serve.export import export_files, export_hideseek_files, read_db
    from cdp_symbolic.serve.game import COLLAB, load_domain

    meta, sessions = read_db(source)
    domain_dir = args.domain or meta.get("domain")
    if not domain_dir or not Path(domain_dir).is_dir():
        raise CdpInputError(
            f"the database names the domain {domain_dir!r}, which is not a folder here; "
            "pass --domain DIR",
            path="--domain",
        )
    dom = load_domain(domain_dir)
    if dom.kind == COLLAB:
        files = export_files(dom.loaded, meta, sessions)
    else:
        files = export_hideseek_files(dom.loaded, meta, sessions)
    write_dir_atomic(Path(args.out), files)
    n = files["episodes.jsonl"].count("\n")
    kind = "collaborative" if dom.kind == COLLAB else "hide-and-seek"
    out.print(f"{len(sessions)} session(s), {n} finished {kind} episode(s)")
    out.print(f"wrote {', '.join(files)} to {args.out}")
    return 0


def dataset_from_sessions(args: argparse.Namespace) -> int:
    """``cdp dataset DOMAIN_DIR --from-sessions DIR --out OUT`` (docs/live.md)."""
    from pathlib import Path

    from cdp_symbolic.artifacts import check_output, current_policy
    from cdp_symbolic.commands.output import console, print_json
    from cdp_symbolic.compiler.pipeline import load
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.learning.predictor import domain_hash
    from cdp_symbolic.serve.session_data import build_session_dataset

    if args.joint or args.switch_prob > 0.0 or args.robots is not None:
        raise CdpInputError(
            "--from-sessions takes the traces as they are: no --joint, --robots or --switch-prob",
            path="--from-sessions",
        )
    if args.format != "jsonl":
        raise CdpInputError("--from-sessions writes JSONL only", path="--format")
    source = Path(args.from_sessions)
    policy = current_policy()
    check_output(
        args.out, type(policy)(policy.command, policy.force, (*policy.protected, source), "--out")
    )
    dom = load(args.domain_dir, args.specs, max_ground_actions=args.max_ground_actions)
    card = build_session_dataset(
        dom.task,
        dom.bank,
        source,
        Path(args.out),
        domain=dom.name,
        domain_hash=domain_hash(dom),
        val_fraction=args.val_fraction,
    )
    if args.json:
        print_json(card)
        return 0
    c = card["counts"]
    console().print(
        f"{c['train'] + c['val']} real episodes ({c['train']} train, {c['val']} val), "
        f"{c['train_prefixes'] + c['val_prefixes']} human steps labelled by the exact "
        f"joint filter; wrote {args.out}"
    )
    return 0
