"""Stage timing and progress callbacks, shared by every pipeline (ground floor: imports
nothing from the package)."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

log = logging.getLogger("cdp_symbolic")

#: ``progress(stage, done, total)``: how far a slow stage has got.
Progress = Callable[[str, int, int], None]


class Timer:
    """Times named stages into a dict and logs each one."""

    def __init__(self) -> None:
        self.timings: dict[str, float] = {}

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        t0 = time.perf_counter()
        yield
        dt = time.perf_counter() - t0
        self.timings[name] = round(dt, 4)
        log.info("%-14s %.3f s", name, dt)
