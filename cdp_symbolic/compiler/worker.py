"""A compile stage in a worker process: ``python -m MODULE``, one request, framed replies.

The compile runs its pure-Python checks in its own process and hands two stages to
workers that start before the PDDL is parsed, so that their imports overlap it: the
CDP table (:mod:`~cdp_symbolic.compiler.table_job`) and unified-planning's reading of
the files plus Fast Downward (:mod:`~cdp_symbolic.compiler.up_job`). A thread would
share the GIL with the checks; a process gets the other core.

The parent pickles one request to the worker's stdin. The worker answers on its
stdout with frames: one kind byte, an 8-byte big-endian length, a pickle. Kind ``p``
is progress ``(done, total)``, passed to the parent's callback; ``l`` a log record
``(logger, level, message)``, logged again in the parent; ``e`` is an error,
a :class:`~cdp_symbolic.errors.CdpError` (re-raised as it is: a bad input keeps its
location) or the text of any other traceback; every other kind is a reply that
:meth:`Worker.take` returns.
"""

from __future__ import annotations

import contextlib
import logging
import os
import pickle
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import traceback
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from cdp_symbolic.errors import CdpError

_HEAD = struct.Struct(">cQ")
Send = Callable[[bytes, object], None]


class Worker:
    """A running worker: :meth:`submit` one request, :meth:`take` its replies in order."""

    def __init__(
        self, module: str, what: str, progress: Callable[[int, int], None] | None = None
    ) -> None:
        self.what = what
        self._progress = progress
        # a file, not a pipe: a chatty worker can never block on a full stderr pipe
        self._err = tempfile.TemporaryFile()
        self._proc = subprocess.Popen(
            # -P: no current folder on sys.path, so no other checkout shadows ours
            [sys.executable, "-P", "-m", module],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self._err,
            env=_same_package_env(),
        )
        self.submitted = False
        self._replies: deque[tuple[bytes, Any]] = deque()
        self._ready = threading.Condition()
        self._done = False
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def submit(self, request: object) -> None:
        """Send the one request (closes the worker's stdin)."""
        assert self._proc.stdin is not None and not self.submitted
        self.submitted = True
        try:
            self._proc.stdin.write(pickle.dumps(request, pickle.HIGHEST_PROTOCOL))
            self._proc.stdin.close()
        except BrokenPipeError:  # the worker died at start; take() says why
            pass

    def _read(self) -> None:
        out = self._proc.stdout
        assert out is not None
        try:
            while (frame := _read_frame(out)) is not None:
                if frame[0] == b"p":
                    if self._progress is not None:
                        self._progress(*frame[1])
                    continue
                if frame[0] == b"l":  # the worker's log record, e.g. a slow-parse notice
                    name, level, message = frame[1]
                    logging.getLogger(name).log(level, "%s", message)
                    continue
                with self._ready:
                    self._replies.append(frame)
                    self._ready.notify_all()
        except Exception:  # noqa: BLE001 - a broken frame: take() reports the worker
            with self._ready:
                self._replies.append((b"e", traceback.format_exc()))
        finally:
            with self._ready:
                self._done = True
                self._ready.notify_all()

    def take(self) -> tuple[bytes, Any]:
        """The next reply ``(kind, value)``; raises the worker's error or its death."""
        with self._ready:
            self._ready.wait_for(lambda: self._replies or self._done)
            frame = self._replies.popleft() if self._replies else None
        if frame is None:
            code = self._proc.wait()
            self._err.seek(0)
            err = self._err.read().decode(errors="replace")
            last = err.strip().splitlines()[-1:] or ["no output"]
            raise CdpError(f"the {self.what} worker stopped (exit code {code}): {last[0]}")
        kind, value = frame
        if kind == b"e":
            if isinstance(value, CdpError):
                raise value
            raise CdpError(f"the {self.what} worker failed:\n{value}")
        return frame

    def cancel(self, grace: float = 5.0) -> None:
        """Stop the worker if it still runs and close its pipes (safe to repeat).

        SIGTERM first: the worker's ``finally`` blocks run (Fast Downward's helper is
        killed, temporary folders go); SIGKILL only if it is not gone in ``grace``
        seconds."""
        if self._proc.stdin is not None and not self._proc.stdin.closed:
            with contextlib.suppress(OSError):
                self._proc.stdin.close()  # a worker still waiting for its request ends
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(grace)
            except subprocess.TimeoutExpired:
                self._proc.kill()
        self._proc.wait()
        self._reader.join()
        for stream in (self._proc.stdin, self._proc.stdout, self._err):
            if stream is not None and not stream.closed:
                stream.close()

    @property
    def returncode(self) -> int | None:
        return self._proc.returncode


def _same_package_env() -> dict[str, str]:
    """The environment, with this ``cdp_symbolic``'s folder first on ``PYTHONPATH``: the
    worker runs the very code the compile runs, installed or not."""
    root = str(Path(__file__).resolve().parents[2])
    path = os.environ.get("PYTHONPATH", "")
    return {**os.environ, "PYTHONPATH": root + (os.pathsep + path if path else "")}


def _read_frame(stream: IO[bytes]) -> tuple[bytes, Any] | None:
    head = stream.read(_HEAD.size)
    if len(head) < _HEAD.size:
        return None
    kind, size = _HEAD.unpack(head)
    body = stream.read(size)
    if len(body) < size:
        return None
    return kind, pickle.loads(body)


def serve(handle: Callable[[Any, Send, contextlib.ExitStack], None]) -> None:
    """The worker's side: read the request, let ``handle(request, send, cleanup)`` answer.

    SIGTERM (the parent's cancel) and SIGINT (Ctrl-C, which reaches the whole process
    group) raise once, wherever the handler is. A ``try``/``finally`` in the handler
    cannot be trusted with that: a signal between a step and its ``try`` (say, right
    after the handler told the parent it is ready) skips the ``finally``. So ``cleanup``
    is an :class:`~contextlib.ExitStack` that is armed before the handler runs: a
    handler registers an undo action (``cleanup.callback(...)``) *before* it acquires
    what the action undoes or tells the parent it may cancel, and the stack is closed
    on every way out (return, error, SIGTERM, SIGINT); a signal that comes while it
    closes is held until it is closed, so the undo actions run whole. The package's
    log records go to the parent as ``l`` frames.
    """
    out = sys.stdout.buffer
    lock = threading.Lock()  # the heartbeat thread sends too

    def send(kind: bytes, value: object) -> None:
        body = pickle.dumps(value, pickle.HIGHEST_PROTOCOL)
        with lock:
            out.write(_HEAD.pack(kind, len(body)) + body)
            out.flush()

    stop = _Stop()
    for sig in _SIGNALS:
        signal.signal(sig, stop)
    _forward_logs(send)

    data = sys.stdin.buffer.read()
    if not data:  # the compile stopped before it had a request
        return
    cleanup = contextlib.ExitStack()
    try:
        try:
            handle(pickle.loads(data), send, cleanup)
        except CdpError as err:
            send(b"e", err)  # it pickles whole (CdpInputError.__reduce__)
        except Exception:  # noqa: BLE001 - reported to the compile, which raises it
            send(b"e", traceback.format_exc())
    finally:
        try:  # a signal that raises right here still reaches the inner finally
            stop.closing = True
        finally:
            cleanup.close()
        stop.exit_if_caught()


_SIGNALS = (signal.SIGTERM, signal.SIGINT)


class _Stop:
    """The worker's SIGTERM/SIGINT handler: the first signal raises (SystemExit, or
    KeyboardInterrupt for Ctrl-C) and both are ignored from then on; while the cleanup
    stack closes it only notes the signal, and the worker exits once it is closed."""

    def __init__(self) -> None:
        self.closing = False
        self.caught: int | None = None

    def __call__(self, signum: int, _frame: object) -> None:
        for sig in _SIGNALS:
            signal.signal(sig, signal.SIG_IGN)
        self.caught = signum
        if not self.closing:
            raise _exit(signum)

    def exit_if_caught(self) -> None:
        if self.caught is not None:
            raise _exit(self.caught)


def _exit(signum: int) -> BaseException:
    return KeyboardInterrupt() if signum == signal.SIGINT else SystemExit(128 + signum)


class _Forward(logging.Handler):
    def __init__(self, send: Send) -> None:
        super().__init__(logging.INFO)
        self._send = send

    def emit(self, record: logging.LogRecord) -> None:
        with contextlib.suppress(Exception):  # a log line never breaks the work
            self._send(b"l", (record.name, record.levelno, record.getMessage()))


def _forward_logs(send: Send) -> None:
    """The ``cdp_symbolic`` loggers' INFO records and above, to the parent."""
    log = logging.getLogger("cdp_symbolic")
    log.setLevel(logging.INFO)
    log.propagate = False
    log.addHandler(_Forward(send))
