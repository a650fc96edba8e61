"""``cdp train DOMAIN_DIR --data DIR --model KIND --out MODEL``: fit a goal predictor."""

from __future__ import annotations

import argparse

from cdp_symbolic.commands.output import console, print_json, table


def add_arguments(p: argparse.ArgumentParser) -> None:
    from cdp_symbolic.learning.predictor import PREDICTORS

    p.add_argument("domain_dir")
    p.add_argument("--data", required=True, help="a folder written by `cdp dataset`")
    p.add_argument("--model", required=True, choices=sorted(PREDICTORS))
    p.add_argument("--out", required=True, help="the model folder to write")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--max-train", type=int, help="use a seeded subsample of this many training sequences"
    )
    p.add_argument("--specs")
    p.add_argument("--json", action="store_true")
    t = p.add_argument_group("transformer (defaults: 4 layers, 8 heads, d_model 128)")
    t.add_argument("--layers", type=int)
    t.add_argument("--heads", type=int)
    t.add_argument("--d-model", type=int)
    t.add_argument("--ff", type=int, help="feed-forward width")
    t.add_argument("--dropout", type=float)
    t.add_argument("--epochs", type=float, help="fractional epochs allowed (default 1)")
    t.add_argument("--batch-size", type=int)
    t.add_argument("--lr", type=float)
    t.add_argument(
        "--labels",
        choices=["soft", "hard"],
        help="soft: the exact posterior of each prefix (default); hard: the goal",
    )
    t.add_argument("--max-steps", type=int, help="stop after this many optimiser steps")
    t.add_argument(
        "--time-limit",
        type=float,
        help="stop after this many seconds (then the result depends on speed)",
    )
    t.add_argument("--threads", type=int, help="torch CPU threads")
    s = p.add_argument_group("sklearn")
    s.add_argument("--C", type=float, dest="C", help="inverse L2 strength (default 10)")
    s.add_argument("--max-prefixes", type=int, help="training prefixes sampled (default 300k)")
    s.add_argument("--max-iter", type=int)
    g = p.add_argument_group("ngram")
    g.add_argument(
        "--ngram-n", type=int, help="context length in previous steps (default 1: a bigram)"
    )
    g.add_argument("--alpha", type=float, help="back-off smoothing strength (default 1)")


def _config(args: argparse.Namespace) -> dict:
    if args.model == "transformer":
        keys = [
            "layers",
            "heads",
            "d_model",
            "ff",
            "dropout",
            "epochs",
            "batch_size",
            "lr",
            "labels",
            "max_steps",
            "time_limit",
        ]
    elif args.model == "sklearn":
        keys = ["C", "max_prefixes", "max_iter"]
    elif args.model == "ngram":
        return {"n": args.ngram_n, "alpha": args.alpha}
    else:
        keys = []
    return {"seed": args.seed, **{k: getattr(args, k) for k in keys}} if keys else {}


def run(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from cdp_symbolic.compiler.pipeline import load
    from cdp_symbolic.learning.io import check_domain, read_card, read_split, subsample_rows
    from cdp_symbolic.learning.predictor import domain_hash, predictor_class

    dom = load(args.domain_dir, args.specs, max_ground_actions=args.max_ground_actions)
    card = read_card(args.data)
    expected = domain_hash(dom)
    check_domain(card["domain_hash"], expected, Path(args.data) / "dataset.json", "the dataset")
    if args.threads:
        import torch

        torch.set_num_threads(args.threads)
    rows = subsample_rows(card, "train", args.max_train, args.seed, "--max-train")
    soft = args.model == "transformer" and (args.labels or "soft") == "soft"
    t0 = time.perf_counter()
    train = read_split(args.data, "train", posteriors=soft, rows=rows)
    val = read_split(args.data, "val", posteriors=False) if args.model == "transformer" else None
    read_s = time.perf_counter() - t0
    cls = predictor_class(args.model)
    extra = {"bank": dom.bank} if args.model == "bayes" else {}
    model = cls(dom.bank.names, dom.bank.vocab.steps, expected, _config(args), **extra)
    log = model.fit(train, val)
    log = {**log, "data": str(args.data), "read_seconds": round(read_s, 2)}
    model.training = log
    model.save(Path(args.out))
    result = {"model": args.model, "out": str(args.out), "config": model.config, "training": log}
    if args.json:
        print_json(result)
        return 0
    out = console()
    out.print(table(f"{args.model} -> {args.out}", ["", "value"], [[k, v] for k, v in log.items()]))
    return 0
