"""Every command-line value is checked here, before any work starts.

One table, keyed by the argparse ``dest``, says what each option accepts; the CLI
calls :func:`check_args` right after parsing, so a bad value gives exit 2 and one
line, and no output folder is created. An option absent from a parser is skipped.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from cdp_symbolic.errors import CdpInputError, suggest

MAX_SAMPLES = 1_000_000  # `cdp sample -n`: the sequences are held and printed at once
MAX_COUNT = 10**9  # any other count: past this nothing finishes on a workstation


@dataclass(frozen=True, slots=True)
class Rule:
    """``kind``: int | float; ``lo``/``hi`` bounds (``lo_open``: lo itself excluded)."""

    kind: type
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False

    def describe(self) -> str:
        what = "an integer" if self.kind is int else "a finite number"
        if self.lo is not None and self.hi is not None and self.hi < 2**62:
            a, b = ("(" if self.lo_open else "["), (")" if self.hi_open else "]")
            return f"{what} in {a}{_fmt(self.lo)}, {_fmt(self.hi)}{b}"
        if self.lo is not None:
            return f"{what} {'>' if self.lo_open else '>='} {_fmt(self.lo)}"
        return what

    def ok(self, v: float) -> bool:
        if isinstance(v, float) and not math.isfinite(v):
            return False
        if self.lo is not None and (v <= self.lo if self.lo_open else v < self.lo):
            return False
        return not (self.hi is not None and (v >= self.hi if self.hi_open else v > self.hi))


def _fmt(x: float) -> str:
    return f"{x:,}" if isinstance(x, int) and abs(x) >= 10_000 else f"{x:g}"


SEED = Rule(int, 0, 2**63 - 1)
COUNT = Rule(int, 1, MAX_COUNT)
PROB = Rule(float, 0.0, 1.0)
FINITE = Rule(float)
POSITIVE = Rule(float, 0.0, lo_open=True)
NONNEG = Rule(float, 0.0)

RULES: dict[str, Rule] = {
    "seed": SEED,
    "trial": SEED,
    "trials": COUNT,
    "episodes": COUNT,
    "samples": COUNT,
    "per_goal": COUNT,
    "n": Rule(int, 0, MAX_SAMPLES),
    "check_limit": COUNT,
    "cdp_limit": COUNT,
    "max_sequences": COUNT,
    "min_length": COUNT,
    "max_train": COUNT,
    "layers": COUNT,
    "heads": COUNT,
    "d_model": COUNT,
    "ff": COUNT,
    "batch_size": COUNT,
    "max_steps": COUNT,
    "threads": COUNT,
    "max_prefixes": COUNT,
    "max_iter": COUNT,
    "ngram_n": COUNT,
    "max_ground_actions": COUNT,
    "max_switches": COUNT,
    "switch_at": COUNT,
    "top": COUNT,
    "max_states": COUNT,
    "max_episodes": COUNT,
    "epsilon": PROB,
    "hazard": PROB,
    "switch_prob": PROB,
    "val_fraction": Rule(float, 0.0, 1.0, lo_open=True, hi_open=True),
    "dropout": Rule(float, 0.0, 1.0, hi_open=True),
    "theta": FINITE,
    "lambda1": NONNEG,
    "lambda2": NONNEG,
    "lam": NONNEG,
    "C": POSITIVE,
    "lr": POSITIVE,
    "epochs": POSITIVE,
    "time_limit": POSITIVE,
    "port": Rule(int, 1, 65535),  # cdp serve
    "max_open": Rule(int, 1, 1_000_000),  # cdp serve
    "noisy": Rule(int, 0, 1000),  # cdp export gr
    "alpha": POSITIVE,
    "workers": COUNT,
}


# help for options that many commands share, where a command gives none
HELP: dict[str, str] = {
    "seed": "random seed: the same seed gives the same bytes",
    "specs": "CC-HTN spec file or folder (default: htn_specs/<name> beside domains/)",
    "workers": "processes; results do not depend on it; capped at the CPU count",
    "json": "print JSON instead of tables",
    "trial": "which trial's random stream to replay",
    "epsilon": "noise: probability of a uniformly random applicable step",
    "problem": "problem file name or stem",
    "domain_dir": "a domain folder: domain.pddl + problem.pddl or problems/ (e.g. "
    "domains/kitchen), or a hide-and-seek map folder",
}


def flag_of(parser: argparse.ArgumentParser, dest: str) -> str:
    for action in parser._actions:
        if action.dest == dest:
            return action.option_strings[0] if action.option_strings else dest
    return dest


def check_args(parser: argparse.ArgumentParser, args: argparse.Namespace) -> list[str]:
    """Raise :class:`CdpInputError` on the first bad value; return warning lines.

    ``--workers`` above the CPU count is clamped, with one warning.
    """
    warnings = []
    for dest, rule in RULES.items():
        v = getattr(args, dest, None)
        if v is None or isinstance(v, bool):
            continue
        if not rule.ok(v):
            flag = flag_of(parser, dest)
            raise CdpInputError(f"expected {rule.describe()}, found {v!r}", path=flag)
    workers = getattr(args, "workers", None)
    cpus = os.cpu_count() or 1
    if isinstance(workers, int) and workers > cpus:
        warnings.append(
            f"warning: --workers {workers} is more than the {cpus} CPUs here; using {cpus}"
        )
        args.workers = cpus
    return warnings


def parse_names(
    text: str | None,
    known: Iterable[str] | None,
    option: str,
    what: str,
    default: Iterable[str] = (),
    canonical: Callable[[str], str] | None = None,
) -> list[str]:
    """A comma-separated name list (``--goals``, ``--methods``, ...), in its order.

    ``None`` (the option not given) is ``default``; anything given must name at least
    one entry. An empty entry (``""``, ``"a,,b"``, ``"a,"``), an unknown name (with a
    did-you-mean) and a name given twice are refused, the latter also when two
    spellings mean one entry (``canonical``: an old alias -> its new name).
    ``known=None`` checks the list's shape only (before the names are known: a
    command can refuse ``--goals ""`` before it loads the domain).
    """
    if text is None:
        return list(default)
    names = [t.strip() for t in text.split(",")]
    if not any(names):
        raise CdpInputError(
            f"expected one or more comma-separated {what} names, found {text!r}", path=option
        )
    valid = None if known is None else list(known)
    seen: dict[str, str] = {}
    for i, name in enumerate(names, 1):
        if not name:
            raise CdpInputError(
                f"expected a {what} name at position {i} of {text!r}, found nothing",
                path=option,
            )
        if valid is not None and name not in valid:
            listed = ", ".join(valid) if len(valid) <= 16 else f"the {len(valid)} {what} names"
            raise CdpInputError(
                f"unknown {what} {name!r}; expected one of {listed}",
                path=option,
                hint=suggest(name, valid),
            )
        key = canonical(name) if canonical else name
        if key in seen:
            same = "" if seen[key] == name else f" (as {seen[key]!r}: the same {what})"
            raise CdpInputError(f"{what} {name!r} is named twice{same}", path=option)
        seen[key] = name
    return names


PATH_INPUTS = (
    "domain_dir",
    "specs",
    "data",
    "belief",
    "study",
    "source",  # cdp sessions export|report
    "from_sessions",  # cdp dataset --from-sessions
    "history_file",  # cdp belief
)


def input_paths(args: argparse.Namespace) -> tuple[Path, ...]:
    """The command's inputs on disk (and the domain's specs folder): never written."""
    from cdp_symbolic.layout import spec_candidates

    found: list[Path] = []
    for dest in (*PATH_INPUTS, "model"):
        v = getattr(args, dest, None)
        if isinstance(v, str) and v and Path(v).exists():
            found.append(Path(v))
    domain = getattr(args, "domain_dir", None)
    if isinstance(domain, str) and domain:
        found.extend(p for p in spec_candidates(domain) if p.exists())
    return tuple(found)
