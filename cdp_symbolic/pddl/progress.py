"""Progress notices for slow stages, through ``logging`` (the library never prints).

A stage wrapped in :func:`heartbeat` says nothing when it is quick. Once it has run
``after`` seconds a background thread logs what it is doing (which file, how large),
then a line every ``every`` seconds, and one closing line with the total time. The
CLI shows the :data:`PROGRESS_LOGGER` records on stderr.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterator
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
