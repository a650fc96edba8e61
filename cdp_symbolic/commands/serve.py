"""``cdp serve DOMAIN_DIR [--method M] [--study STUDY.yaml] [--db PATH] [--host H] [--port P]``.

A browser page and a JSON API for live sessions (docs/live.md): a person in the
human's seat (the kitchen) or the hider's (hide-and-seek), a method in the robot's,
every turn stored in SQLite. Needs the ``serve`` extra (fastapi, uvicorn, rapidfuzz).
"""

from __future__ import annotations

import argparse
import sys

EXTRA = ("fastapi", "uvicorn", "rapidfuzz")
DB_NAME = "sessions.db"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("domain_dir")
    p.add_argument(
        "--method", default=None, help="the robot's method (default: cdp, or the seeker's)"
    )
    p.add_argument("--study", default=None, help="a live study file (docs/live.md)")
    p.add_argument(
        "--db",
        default=None,
        help=f"the sessions database, a file in a folder this toolkit writes "
        f"(default: out/serve/<domain>/{DB_NAME})",
    )
    p.add_argument("--host", default="127.0.0.1", help="the address to bind (default: 127.0.0.1)")
    p.add_argument("--port", type=int, default=8765, help="the TCP port (default: 8765)")
    p.add_argument(
        "--epsilon", type=float, default=0.0, help="the robot's filter: human noise it assumes"
    )
    p.add_argument(
        "--max-open", type=int, default=1000, help="open sessions the server holds at most"
    )


def require_extra() -> None:
    """One line naming the extra when fastapi / uvicorn / rapidfuzz is missing."""
    import importlib.util

    from cdp_symbolic.errors import CdpInputError

    missing = [m for m in EXTRA if importlib.util.find_spec(m) is None]
    if missing:
        raise CdpInputError(
            f"cdp serve needs {', '.join(missing)}: pip install 'cdp_symbolic[serve]'",
            path="cdp serve",
        )


def build_service(args: argparse.Namespace):
    """The Service for ``args`` (shared by the command and the tests' servers)."""
    from pathlib import Path

    from cdp_symbolic.errors import CdpInputError, suggest
    from cdp_symbolic.evaluation.options import EvalOptions
    from cdp_symbolic.serve.game import COLLAB, load_domain
    from cdp_symbolic.serve.service import Service
    from cdp_symbolic.serve.store import open_store
    from cdp_symbolic.serve.study import load_study

    if not 1 <= args.port <= 65535:
        raise CdpInputError(f"expected an integer in [1, 65535], found {args.port}", path="--port")
    if not 1 <= args.max_open <= 1_000_000:
        raise CdpInputError(
            f"expected an integer in [1, 1,000,000], found {args.max_open}", path="--max-open"
        )
    domain = load_domain(args.domain_dir, getattr(args, "max_ground_actions", None))
    method = args.method or (
        "cdp" if domain.kind == COLLAB or "cdp" in domain.methods else domain.methods[0]
    )
    if method not in domain.methods:
        raise CdpInputError(
            f"unknown method {method!r}",
            path="--method",
            hint=suggest(method, list(domain.methods)),
        )
    study = None
    if args.study:
        study = load_study(args.study, list(domain.methods), list(domain.goals))
    db = Path(args.db) if args.db else Path("out") / "serve" / domain.name / DB_NAME
    meta = {"domain": str(Path(args.domain_dir).resolve()), "epsilon": repr(float(args.epsilon))}
    store = open_store(db, meta)
    options = EvalOptions.from_mapping({"epsilon": args.epsilon})
    return Service(
        domain, store, method=method, options=options, study=study, max_open=args.max_open
    )


def run(args: argparse.Namespace) -> int:
    require_extra()
    import uvicorn

    from cdp_symbolic.serve.app import build_app

    service = build_service(args)
    if args.host not in ("127.0.0.1", "localhost", "::1"):
        sys.stderr.write(
            f"warning: --host {args.host} exposes the sessions beyond this machine, over "
            "plain HTTP (tokens travel in clear): put TLS in front of it\n"
        )
    host = "[" + args.host + "]" if ":" in args.host else args.host
    sys.stderr.write(
        f"cdp serve: {service.domain.name} ({service.domain.kind}), method {service.method}, "
        f"database {service.store.path}; open http://{host}:{args.port}\n"
    )
    sys.stderr.flush()
    try:
        uvicorn.run(build_app(service), host=args.host, port=args.port, log_level="warning")
    finally:
        service.store.close()
    return 0
