"""Progress notices for slow stages, through ``logging`` (the library never prints).

A stage wrapped in :func:`heartbeat` says nothing when it is quick. Once it has run
``after`` seconds a background thread logs what it is doing (which file, how large),
then a line every ``every`` seconds, and one closing line with the total time. The
CLI shows the :data:`PROGRESS_LOGGER` records on stderr.

:func:`hold` keeps progress back while a command may still refuse its input, so that
a refusal is the first line on stderr: progress updates and :data:`PROGRESS_LOGGER`
records (a worker's included) wait until :meth:`Held.release`; an error drops them.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

PROGRESS_LOGGER = "cdp_symbolic.progress"
QUIET_SECONDS = 2.0  # a stage shorter than this stays silent
EVERY_SECONDS = 10.0


def size_text(n_bytes: int) -> str:
    """``5242880`` -> ``"5.2 MB"`` (decimal units, like ``ls --si``)."""
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:.1f} {unit}"
    return f"{n_bytes} B"


@contextmanager
def heartbeat(
    what: str,
    after: float = QUIET_SECONDS,
    every: float = EVERY_SECONDS,
    logger: logging.Logger | None = None,
) -> Iterator[None]:
    """Log ``what ...`` if the block runs longer than ``after`` seconds, then every
    ``every`` seconds, then ``what ... done in N s``."""
    log = logger or logging.getLogger(PROGRESS_LOGGER)
    done = threading.Event()
    spoke = threading.Event()
    start = time.perf_counter()

    def beat() -> None:
        if done.wait(after):
            return
        spoke.set()
        log.info("%s ...", what)
        while not done.wait(every):
            log.info("%s ... %.0f s", what, time.perf_counter() - start)

    thread = threading.Thread(target=beat, name="cdp-heartbeat", daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()
        if spoke.is_set():
            log.info("%s ... done in %.0f s", what, time.perf_counter() - start)


class Held(logging.Filter):
    """Progress held back until :meth:`release`: the latest ``(done, total)`` of each
    stage and every :data:`PROGRESS_LOGGER` record, in order. Thread-safe: workers'
    reader threads report through it."""

    def __init__(self, progress: Callable[[str, int, int], None] | None) -> None:
        super().__init__()
        self._progress = progress
        self._lock = threading.Lock()
        self._stages: dict[str, tuple[int, int]] = {}
        self._records: list[logging.LogRecord] = []
        self._released = False
        self._dropped = False

    def __call__(self, stage: str, done: int, total: int) -> None:
        """The progress callback: passed on once released, else kept (the latest)."""
        with self._lock:
            if self._dropped:
                return
            if not self._released:
                self._stages[stage] = (done, total)
                return
        if self._progress is not None:
            self._progress(stage, done, total)

    def filter(self, record: logging.LogRecord) -> bool:
        with self._lock:
            if self._released:
                return True
            if not self._dropped:
                self._records.append(record)
            return False

    def release(self) -> None:
        """Show what was held, and from now on everything as it comes."""
        with self._lock:
            if self._released or self._dropped:
                return
            self._released = True
            stages, records = dict(self._stages), list(self._records)
            self._stages.clear()
            self._records.clear()
        log = logging.getLogger(PROGRESS_LOGGER)
        log.removeFilter(self)
        for record in records:
            log.handle(record)
        if self._progress is not None:
            for stage, (done, total) in stages.items():
                self._progress(stage, done, total)

    def drop(self) -> None:
        """Forget what was held, and what comes later (the command failed: its error is
        what to show; a worker still running may report before it is stopped)."""
        with self._lock:
            self._dropped = True
            self._stages.clear()
            self._records.clear()
        logging.getLogger(PROGRESS_LOGGER).removeFilter(self)


@contextmanager
def hold(progress: Callable[[str, int, int], None] | None) -> Iterator[Held]:
    """Hold ``progress`` and the progress logger's records back (see :class:`Held`) until
    the block calls ``release()`` or ends; if it raises, they are dropped."""
    held = Held(progress)
    logging.getLogger(PROGRESS_LOGGER).addFilter(held)
    try:
        yield held
    except BaseException:
        held.drop()
        raise
    held.release()
