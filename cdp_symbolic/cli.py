"""The command line: the only place that prints, parses argv and picks exit codes.

Exit codes: 0 success, 1 a check failed, 2 bad input (one ``path:line:col`` message
on stderr, no traceback), 130 interrupted.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Sequence

from cdp_symbolic.errors import CdpError, CdpInputError

# name -> module under cdp_symbolic.commands with add_arguments(parser) and run(args) -> int
COMMANDS: dict[str, str] = {
    "ground": "ground",
    "compile": "compile",
    "sample": "sample",
    "belief": "belief",
    "eval": "evaluate",
    "play": "play",
    "dataset": "dataset",
    "train": "train",
    "eval-predictor": "eval_predictor",
    "diagnose": "diagnose",
    "sweep": "sweep",
    "serve": "serve",
    "sessions": "sessions",
    "export": "export",
    "gr-score": "gr_score",
    "generate": "generate",
}

HELP: dict[str, str] = {
    "ground": "parse and ground a PDDL domain; print a summary",
    "compile": "check a domain + CC-HTN specs, compile policy banks, precompute CDPs",
    "sample": "draw uniform linearizations of one goal",
    "belief": "exact posterior, next steps and M(s,H) after a joint history",
    "eval": "run every goal x trial x method and write results, tables and charts",
    "play": "print one episode turn by turn",
    "dataset": "sample training sequences with exact Bayes posteriors per prefix",
    "train": "train a goal predictor (transformer, sklearn, ngram)",
    "eval-predictor": "measure a goal predictor against the exact Bayes belief",
    "diagnose": "exact goal ambiguity: wcd per pair, identification time, revealing steps",
    "sweep": "run a study file's grid of cells (joblib or Ray), resumable, into one table",
    "serve": "a browser page and JSON API for live sessions with people, stored in SQLite",
    "sessions": "export and report live sessions (cdp serve's database) like cdp eval",
    "export": "write the goals as HDDL (hddl) or as a goal-recognition benchmark (gr)",
    "gr-score": "score the exact recogniser on a goal-recognition benchmark folder",
    "generate": "write a family of synthetic PDDL + CC-HTN task domains from parameters",
}


def _with_defaults(p: argparse.ArgumentParser) -> None:
    """Every option's help ends with its default, or says it is required."""
    from cdp_symbolic.commands.args import HELP as SHARED_HELP

    for a in p._actions:
        if not a.option_strings:
            a.help = a.help or SHARED_HELP.get(a.dest)
            continue
        if a.default is argparse.SUPPRESS:
            continue
        text = a.help or SHARED_HELP.get(a.dest, "")
        if "default" in text:
            a.help = text
            continue
        if a.required:
            tail = "(required)"
        elif isinstance(a, argparse._StoreTrueAction):
            tail = "(default: off)"
        else:
            tail = "(default: none)" if a.default is None else "(default: %(default)s)"
        a.help = f"{text} {tail}" if text else tail


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # exit 2, one line, no traceback
        sys.stderr.write(f"{self.prog}: error: {message} (see {self.prog} --help)\n")
        raise SystemExit(2)


def _module(name: str):
    import importlib

    return importlib.import_module(f"cdp_symbolic.commands.{COMMANDS[name]}")


def available() -> list[str]:
    """Registered commands whose module is installed (tests require all of them)."""
    import importlib.util

    return [
        n
        for n, mod in COMMANDS.items()
        if importlib.util.find_spec(f"cdp_symbolic.commands.{mod}") is not None
    ]


def build_parser(only: str | None = None, chosen: str | None = None) -> argparse.ArgumentParser:
    """The ``cdp`` parser (``only``: the ``cdp-<only>`` one). ``chosen``: the command
    about to run, the only one whose options are built (each command's options import
    its modules: about 0.15 s for all of them); the others stay listed."""
    if only is not None:
        p = _Parser(prog=f"cdp-{only}", description=HELP[only])
        _module(only).add_arguments(p)
        _common(p)
        _with_defaults(p)
        return p
    p = _Parser(
        prog="cdp", description="cdp_symbolic: Critical Decision Points over PDDL + CC-HTNs"
    )
    from cdp_symbolic import __version__

    p.add_argument("--version", action="version", version=f"cdp_symbolic {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in available():
        sp = sub.add_parser(name, help=HELP[name], description=HELP[name])
        if chosen is not None and name != chosen:
            continue
        _module(name).add_arguments(sp)
        _common(sp)
        _with_defaults(sp)
    return p


# options that name an output: (dest, kind) -- "folder" is a marked output folder, the
# others single files of that type (artifacts.FILE_TYPES)
OUTPUTS = (("out", "folder"), ("gif", "gif"), ("plot", "png"))


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("-v", "--verbose", action="store_true", help="log each stage's timing")
    if any(a.dest == "domain_dir" for a in p._actions):  # the commands that ground a domain
        from cdp_symbolic.grounding.ground import DEFAULT_MAX_GROUND_ACTIONS

        p.add_argument(
            "--max-ground-actions",
            type=int,
            metavar="N",
            default=DEFAULT_MAX_GROUND_ACTIONS,
            help="refuse domains estimated to ground into more actions "
            f"(default: {DEFAULT_MAX_GROUND_ACTIONS:,})",
        )
    dests = {a.dest for a in p._actions}
    if any(d in dests for d, _ in OUTPUTS):
        p.add_argument(
            "--force",
            action="store_true",
            help="replace an output folder this toolkit wrote even if another command "
            "wrote it or it holds other files (never an unmarked folder, nor, for a "
            "single file, another type of file or another command's file; default: off)",
        )


def _output_policy(parser: argparse.ArgumentParser, args: argparse.Namespace, command: str):
    """Check every output path before any work; the policy the writers obey."""
    from cdp_symbolic.artifacts import OutputPolicy, check_output
    from cdp_symbolic.commands.args import check_args, flag_of, input_paths

    for line in check_args(parser, args):
        sys.stderr.write(line + "\n")
    policy = OutputPolicy(
        command=command, force=bool(getattr(args, "force", False)), protected=input_paths(args)
    )
    for dest, kind in OUTPUTS:
        value = getattr(args, dest, None)
        if value is not None:
            check_output(
                value,
                OutputPolicy(policy.command, policy.force, policy.protected, flag_of(parser, dest)),
                kind=kind,
            )
    return policy


def _subparser(
    parser: argparse.ArgumentParser, name: str, args: argparse.Namespace | None = None
) -> argparse.ArgumentParser:
    """The parser of command ``name``; with ``args``, of its chosen sub-command too
    (``cdp export hddl``), so that errors name that parser's flags."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            sp = action.choices[name]
            inner = next(
                (a for a in sp._actions if isinstance(a, argparse._SubParsersAction)), None
            )
            chosen = getattr(args, inner.dest, None) if inner is not None and args else None
            return inner.choices[chosen] if chosen in (inner.choices if inner else {}) else sp
    return parser


def _run(argv: Sequence[str] | None, only: str | None) -> int:
    words = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(only, words[0] if words and words[0] in COMMANDS else None)
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(name)s: %(message)s",
        stream=sys.stderr,
    )
    logging.getLogger("cdp_symbolic.progress").setLevel(logging.INFO)  # slow stages, always
    command = only or args.command
    run: Callable[[argparse.Namespace], int] = _module(command).run
    try:
        from cdp_symbolic.artifacts import output_policy

        sub = parser if only else _subparser(parser, command, args)
        with output_policy(_output_policy(sub, args, command)):
            return run(args)
    except CdpInputError as err:
        if err.param is not None:  # library code names the parameter; show the flag
            from dataclasses import replace

            from cdp_symbolic.commands.args import flag_of

            flag = flag_of(parser if only else _subparser(parser, command, args), err.param)
            if flag == err.param:  # no such option here: argparse's spelling of the name
                flag = "--" + err.param.replace("_", "-")
            err = replace(err, path=flag, param=None)
        sys.stderr.write(f"{err.render()}\n")
        return 2
    except CdpError as err:
        sys.stderr.write(f"error: {err}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130


def main(argv: Sequence[str] | None = None) -> None:
    """``cdp SUBCOMMAND ...``"""
    raise SystemExit(_run(argv, None))


def compile_main(argv: Sequence[str] | None = None) -> None:
    """``cdp-compile DOMAIN_DIR ...`` (the same as ``cdp compile``)."""
    raise SystemExit(_run(argv, "compile"))


if __name__ == "__main__":
    main()
