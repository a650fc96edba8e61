"""Where a sweep's cells run: in this process, in joblib workers, or as Ray tasks.

Every backend yields ``(job, rows)`` in the order of the jobs it was given, and each
cell is the same pure function :func:`~cdp_symbolic.evaluation.sweep.run_cell` of the
domain's task and bank and the cell; so the backend changes only the wall time.
Ray is imported here, lazily, and only when asked for.

joblib's loky workers outlive their parent by their idle timeout (5 minutes) when the
parent is killed with SIGKILL (nothing is left to stop them); each worker therefore
runs a watchdog thread that exits the worker within :data:`WATCH_SECONDS` of the
parent's death.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections.abc import Iterator, Sequence
from typing import Any

from cdp_symbolic.errors import CdpError
from cdp_symbolic.evaluation.sweep_cell import CellJob, run_cell

log = logging.getLogger("cdp_symbolic")

BACKENDS = ("joblib", "ray")
WATCH_SECONDS = 0.5  # how often a worker checks that the sweep's process is alive
Payloads = dict[str, tuple[Any, Any]]  # domain name -> (GroundTask, PolicyBank)


def run_cells(
    backend: str,
    jobs: Sequence[CellJob],
    payloads: Payloads,
    workers: int = 1,
    address: str | None = None,
) -> Iterator[tuple[CellJob, list[dict[str, Any]]]]:
    if backend not in BACKENDS:
        raise CdpError(f"unknown backend {backend!r}; expected one of {', '.join(BACKENDS)}")
    if not jobs:
        return iter(())
    if backend == "ray":
        return _ray(jobs, payloads, workers, address)
    return _joblib(jobs, payloads, workers)


def _joblib(
    jobs: Sequence[CellJob], payloads: Payloads, workers: int
) -> Iterator[tuple[CellJob, list[dict[str, Any]]]]:
    if workers <= 1:
        for job in jobs:
            yield job, run_cell(*payloads[job.cell.domain], job)
        return
    from joblib import Parallel, delayed, parallel_config

    with parallel_config(backend="loky", initializer=watch_parent, initargs=(os.getpid(),)):
        par = Parallel(n_jobs=workers, return_as="generator")
    results = par(delayed(run_cell)(*payloads[j.cell.domain], j) for j in jobs)
    yield from zip(jobs, results, strict=True)


def watch_parent(parent: int) -> None:
    """A worker's initializer: a daemon thread that ends the worker (``os._exit``) once
    ``parent`` is no longer its parent process (it died, and the worker was adopted)."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(WATCH_SECONDS)
        os._exit(1)

    threading.Thread(target=watch, name="cdp-parent-watchdog", daemon=True).start()


def _ray(
    jobs: Sequence[CellJob], payloads: Payloads, workers: int, address: str | None
) -> Iterator[tuple[CellJob, list[dict[str, Any]]]]:
    try:
        import ray
    except ImportError as err:
        raise CdpError("the ray backend needs Ray: pip install -e '.[ray]'") from err
    t0 = time.perf_counter()
    started = not ray.is_initialized()
    if started:
        kw: dict[str, Any] = {
            "include_dashboard": False,
            "logging_level": logging.WARNING,
            "log_to_driver": False,
        }
        if address:
            ray.init(address=address, **kw)
        else:  # a local cluster of `workers` CPUs, with a modest object store
            ray.init(num_cpus=max(1, workers), object_store_memory=200 * 2**20, **kw)
    log.info("ray.init       %.3f s", time.perf_counter() - t0)
    refs: list[Any] = []
    got = 0
    try:
        shared = {name: ray.put(p) for name, p in payloads.items()}
        task = ray.remote(num_cpus=1, max_retries=0)(_ray_cell)
        refs = [task.remote(shared[j.cell.domain], j) for j in jobs]
        for k, (job, ref) in enumerate(zip(jobs, refs, strict=True)):
            try:
                rows = ray.get(ref)
            except ray.exceptions.RayTaskError as err:
                cause = getattr(err, "cause", None)
                if isinstance(cause, CdpError):  # a reported problem, as joblib would raise
                    raise cause from None
                raise  # a bug: keep Ray's remote traceback
            if k == 0:
                log.info("ray first cell %.3f s after ray.init began", time.perf_counter() - t0)
            got += 1
            yield job, rows
    finally:
        for ref in refs[got:]:  # interrupted or failed: stop the cells still running
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def _ray_cell(payload: tuple[Any, Any], job: CellJob) -> list[dict[str, Any]]:
    return run_cell(payload[0], payload[1], job)
