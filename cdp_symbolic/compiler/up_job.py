"""unified-planning's reading of the PDDL and Fast Downward, in a worker beside the checks.

The compile grounds from its own checked outlines of the files
(:func:`~cdp_symbolic.grounding.lifted.lift_outline`; ``tests/test_lifted.py`` shows
that it gives the task unified-planning's problem gives). unified-planning still
reads every file the compile accepts, as the safety net it has always been, and Fast
Downward still confirms each goal condition; both need unified-planning, whose import
alone takes about 0.9 s. This worker (:mod:`~cdp_symbolic.compiler.worker`) starts
before the PDDL is read, imports unified-planning while the compile loads the specs,
and once the outline checks have passed it parses the files, checks their problem
kind, and runs :func:`~cdp_symbolic.compiler.reachability.fd_reachable_cached`.

Replies: ``k`` once the files have been read (a reading error is an ``e`` reply
with the file's location), then ``f`` with Fast Downward's results and cache.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from cdp_symbolic.compiler.worker import Send, Worker, serve
from cdp_symbolic.errors import CdpError, CdpInputError
from cdp_symbolic.pddl.source import Source

Condition = tuple[tuple[bool, str], ...]
FdResults = dict[str, tuple[bool, int | None]]


@dataclass(frozen=True, slots=True)
class UpRequest:
    """The files as the compile read them (text, not paths: a file saved meanwhile
    cannot split the compile between two versions), and Fast Downward's work."""

    domain: Source
    problem: Source
    conditions: dict[str, Condition] | None  # None: no Fast Downward (--no-fd)
    cache: dict[str, Any]


class UpJob:
    """The worker: :meth:`submit` once the outlines are checked, then :meth:`parsed`
    (unified-planning's verdict) and :meth:`fd` (Fast Downward's results)."""

    def __init__(self, progress: Callable[[int, int], None] | None = None) -> None:
        self._worker = Worker("cdp_symbolic.compiler.up_job", "unified-planning", progress)
        self._parse_error: CdpError | None = None
        self._parsed = False

    @property
    def submitted(self) -> bool:
        return self._worker.submitted

    def submit(self, request: UpRequest) -> None:
        self._worker.submit(request)

    def parsed(self) -> None:
        """Wait until unified-planning has read the files; raise its error if it failed."""
        if not self._parsed:
            self._parsed = True
            try:
                self._worker.take()
            except CdpError as err:
                self._parse_error = err
        if self._parse_error is not None:
            raise self._parse_error

    def parse_error(self) -> CdpInputError | None:
        """unified-planning's error on the submitted files, or None: also when nothing
        was submitted (an error before that point comes first) and when the worker
        itself failed (the caller's own error is then the one to report)."""
        if not self.submitted:
            return None
        try:
            self.parsed()
        except CdpInputError as err:
            return err
        except CdpError:
            pass  # the worker failed, not the files
        return None

    def fd(self) -> tuple[FdResults, dict[str, Any]]:
        self.parsed()
        return self._worker.take()[1]  # type: ignore[no-any-return]

    def cancel(self) -> None:
        self._worker.cancel()


def _handle(request: UpRequest, send: Send, cleanup: contextlib.ExitStack) -> None:
    from cdp_symbolic.compiler.reachability import fd_reachable_cached
    from cdp_symbolic.pddl.reader import read_sources

    model = read_sources(request.domain, request.problem)  # our checks again (ms), then UP
    send(b"k", None)
    if request.conditions is None:
        send(b"f", ({}, {}))
        return
    progress = lambda k, n: send(b"p", (k, n))  # noqa: E731 - goals run by Fast Downward
    # the FD helper's kill and temp folder go on cleanup: a cancel's SIGTERM leaks neither
    send(b"f", fd_reachable_cached(model, request.conditions, request.cache, progress, cleanup))


def _warm() -> None:
    """Import unified-planning while the compile reads the specs (the request waits)."""
    from unified_planning.environment import get_environment
    from unified_planning.io import PDDLReader  # noqa: F401

    get_environment().credits_stream = None


if __name__ == "__main__":  # run as -m: pickle the classes under their module's name
    from cdp_symbolic.compiler import up_job

    up_job._warm()
    serve(up_job._handle)
