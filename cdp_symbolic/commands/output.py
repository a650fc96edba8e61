"""Shared printing helpers for the commands: rich tables, progress, JSON."""

from __future__ import annotations

import json
import sys
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from typing import Any

from rich.console import Console
from rich.table import Table


def console() -> Console:
    return Console(file=sys.stdout, highlight=False, soft_wrap=True)


def table(title: str | None, columns: list[str], rows: list[list[Any]]) -> Table:
    t = Table(title=title, show_lines=False)
    for c in columns:
        t.add_column(c, overflow="fold")
    for r in rows:
        t.add_row(*[str(x) for x in r])
    return t


def print_json(obj: Any) -> None:
    sys.stdout.write(json.dumps(obj, indent=2, ensure_ascii=False, allow_nan=False) + "\n")


@contextmanager
def progress_bar() -> Iterator[Any]:
    """A callback ``(stage, done, total)`` that drives a rich progress bar on stderr."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    err = Console(file=sys.stderr)
    if not err.is_terminal:  # logs and pipes: one plain line per tenth of the work
        import time

        start, shown = time.perf_counter(), {}

        def plain(stage: str, done: int, total: int) -> None:
            tenth = 10 * done // max(total, 1)
            if total >= 10 and tenth > shown.get(stage, 0):
                shown[stage] = tenth
                sys.stderr.write(
                    f"{stage}: {done}/{total} ({10 * tenth}%), "
                    f"{time.perf_counter() - start:.0f} s\n"
                )
                sys.stderr.flush()

        yield plain
        return
    with Progress(
        TextColumn("{task.description:<14}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=err,
        transient=True,
    ) as prog:
        tasks: dict[str, Any] = {}

        def update(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = prog.add_task(stage, total=total)
            prog.update(tasks[stage], completed=done, total=total)

        yield update


def sci(n: int) -> str:
    """An exact int in scientific notation: 1.23e+45 (exact below 1e6)."""
    if n < 1_000_000:
        return str(n)
    s = str(n)
    return f"{s[0]}.{s[1:3]}e+{len(s) - 1}"


def parse_methods(
    text: str | None, registry: Iterable[str], default: Iterable[str], option: str = "--methods"
) -> list[str]:
    """A comma-separated method list checked against ``registry`` (input errors, exit 2);
    see :func:`cdp_symbolic.commands.args.parse_names`."""
    from cdp_symbolic.commands.args import parse_names

    return parse_names(text, registry, option, "method", default)
