"""The compile's worker processes: a chatty or dying worker never hangs the compile."""

from __future__ import annotations

import threading

import pytest

from cdp_symbolic.compiler.worker import Worker
from cdp_symbolic.errors import CdpError

CHATTY = """
import sys
from cdp_symbolic.compiler.worker import serve

def handle(request, send):
    sys.stderr.write("x" * 1_000_000)  # far past a pipe's buffer
    sys.stderr.flush()
    send(b"p", (1, 2))
    send(b"r", request * 2)

serve(handle)
"""

DYING = """
import sys
sys.stderr.write("first line\\nthe last words\\n")
sys.exit(7)
"""


def _module(tmp_path, monkeypatch, name: str, text: str) -> str:
    (tmp_path / f"{name}.py").write_text(text)
    monkeypatch.setenv("PYTHONPATH", str(tmp_path))
    return name


def test_a_chatty_worker_answers(tmp_path, monkeypatch) -> None:
    seen: list[tuple[int, int]] = []
    module = _module(tmp_path, monkeypatch, "chatty", CHATTY)
    job = Worker(module, "chatty", lambda k, n: seen.append((k, n)))
    job.submit(21)
    got: list[object] = []
    waiter = threading.Thread(target=lambda: got.append(job.take()), daemon=True)
    waiter.start()
    waiter.join(60)  # a stderr pipe left unread would block the worker for ever
    job.cancel()
    assert got == [(b"r", 42)] and seen == [(1, 2)]


def test_a_dying_worker_is_an_error_naming_its_last_words(tmp_path, monkeypatch) -> None:
    job = Worker(_module(tmp_path, monkeypatch, "dying", DYING), "dying")
    job.submit(None)
    with pytest.raises(CdpError, match=r"the dying worker stopped \(exit code 7\): the last words"):
        job.take()
    job.cancel()
    job.cancel()
