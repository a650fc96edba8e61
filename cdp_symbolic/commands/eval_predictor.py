"""``cdp eval-predictor DOMAIN_DIR --data DIR --model MODEL``: a predictor vs exact Bayes."""

from __future__ import annotations

import argparse

from cdp_symbolic.commands.output import console, print_json, table


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("domain_dir")
    p.add_argument("--data", required=True, help="a folder written by `cdp dataset`")
    p.add_argument(
        "--model",
        required=True,
        help="a model folder from `cdp train`, or 'bayes' for the exact predictor",
    )
    p.add_argument("--max-sequences", type=int, help="a seeded subsample of the val split")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--min-length",
        type=int,
        default=1,
        help="score only prefixes of at least this many steps (default 1: all)",
    )
    p.add_argument(
        "--plot",
        help="PNG path (default: MODEL/accuracy_vs_prefix.png, or "
        "DATA/accuracy_vs_prefix_bayes.png)",
    )
    p.add_argument("--no-plot", action="store_true")
    p.add_argument("--specs")
    p.add_argument("--json", action="store_true")


def run(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    import numpy as np

    from cdp_symbolic.compiler.pipeline import load
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.learning.io import check_domain, read_card, read_split, subsample_rows
    from cdp_symbolic.learning.metrics import evaluate
    from cdp_symbolic.learning.predictor import domain_hash, load_predictor

    dom = load(args.domain_dir, args.specs, max_ground_actions=args.max_ground_actions)
    card = read_card(args.data)
    check_domain(
        card["domain_hash"], domain_hash(dom), Path(args.data) / "dataset.json", "the dataset"
    )
    predictor = load_predictor(args.model, dom)
    rows = subsample_rows(card, "val", args.max_sequences, args.seed, "--max-sequences")
    val = read_split(args.data, "val", posteriors=True, rows=rows, dtype=np.float64)
    if args.min_length < 1:
        raise CdpInputError("expected --min-length >= 1", path="--min-length")
    t0 = time.perf_counter()
    proba = predictor.prefix_proba(val)
    seconds = time.perf_counter() - t0
    keep = val.prefix_length() >= args.min_length
    result = {
        "model": str(args.model),
        "kind": predictor.kind,
        "data": str(args.data),
        "sequences": len(val),
        "min_length": args.min_length,
        **evaluate(
            proba[keep], val.prefix_goal()[keep], val.posteriors[keep], val.prefix_length()[keep]
        ),
        "predict_seconds": round(seconds, 3),
        "training": predictor.training,
    }
    if not args.no_plot:
        from cdp_symbolic.learning.plots import plot_accuracy

        default = (
            Path(args.model) / "accuracy_vs_prefix.png"
            if args.model != "bayes"
            else Path(args.data) / "accuracy_vs_prefix_bayes.png"
        )
        result["plot"] = str(
            plot_accuracy(
                result["by_prefix_length"],
                args.plot or default,
                f"{predictor.kind} on {dom.name} val ({len(val)} sequences)",
            )
        )
    if args.json:
        print_json(result)
        return 0
    out = console()
    keys = [
        "accuracy_top1",
        "accuracy_top3",
        "nll",
        "ece",
        "kl_to_bayes",
        "agreement_with_bayes_top1",
    ]
    rows_out = [
        [k, f"{result[k]:.4f}", f"{result['bayes_' + k]:.4f}" if "bayes_" + k in result else ""]
        for k in keys
    ]
    out.print(
        table(
            f"{predictor.kind} vs exact Bayes on {result['prefixes']} val prefixes "
            f"({len(val)} sequences)",
            ["metric", "predictor", "exact Bayes"],
            rows_out,
        )
    )
    out.print(
        table(
            "accuracy by prefix length",
            ["k", "prefixes", "top-1", "Bayes top-1", "top-3", "Bayes top-3"],
            [
                [
                    r["prefix_length"],
                    r["prefixes"],
                    f"{r['accuracy_top1']:.3f}",
                    f"{r['bayes_accuracy_top1']:.3f}",
                    f"{r['accuracy_top3']:.3f}",
                    f"{r['bayes_accuracy_top3']:.3f}",
                ]
                for r in result["by_prefix_length"]
            ],
        )
    )
    if result["invalid_predictions"]:
        out.print(
            f"{result['invalid_predictions']} predictions were not distributions (NaN, "
            "infinity or a negative entry); each counts as wrong"
        )
    if "plot" in result:
        out.print(f"plot: {result['plot']}")
    return 0
