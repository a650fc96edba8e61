"""The compile's worker processes: a chatty, dying or cancelled worker never hangs the
compile, leaks nothing, runs our own code, and its log records reach the parent."""

from __future__ import annotations

import logging
import threading

import pytest

from cdp_symbolic.compiler.worker import Worker
from cdp_symbolic.errors import CdpError

CHATTY = """
import sys
from cdp_symbolic.compiler.worker import serve

def handle(request, send, cleanup):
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


SLOW_WITH_CLEANUP = """
import logging, sys, time
from pathlib import Path
from cdp_symbolic.compiler.worker import serve

def handle(request, send, cleanup):
    marker = Path(request)
    logging.getLogger("cdp_symbolic.progress").info("working on %s", marker.name)
    # armed before the parent may cancel: no window between "ready" and a try block
    cleanup.callback(marker.write_text, "cleaned up")
    send(b"k", None)
    time.sleep(60)

serve(handle)
"""


def test_cancel_lets_the_worker_clean_up_and_logs_reach_the_parent(
    tmp_path, monkeypatch, caplog
) -> None:
    caplog.set_level(logging.INFO, logger="cdp_symbolic")
    job = Worker(_module(tmp_path, monkeypatch, "slow", SLOW_WITH_CLEANUP), "slow")
    marker = tmp_path / "marker"
    job.submit(str(marker))
    assert job.take() == (b"k", None)  # its cleanup is armed now
    job.cancel()  # SIGTERM at once: the cleanup stack runs, wherever the handler was
    assert marker.read_text() == "cleaned up"
    assert job.returncode is not None
    assert any("working on marker" in r.getMessage() for r in caplog.records)


def test_a_cdp_symbolic_in_the_current_folder_does_not_shadow_ours(
    root, tmp_path, monkeypatch
) -> None:
    from cdp_symbolic.compiler.compile import Options, compile_domain

    (tmp_path / "cdp_symbolic").mkdir()
    (tmp_path / "cdp_symbolic" / "__init__.py").write_text("raise ImportError('shadow')\n")
    monkeypatch.chdir(tmp_path)
    rep = compile_domain(root / "domains" / "furniture", tmp_path / "out", opts=Options())
    assert rep.written


CLEANUP_UNDER_FIRE = """
import sys, time
from pathlib import Path
from cdp_symbolic.compiler.worker import serve

def handle(request, send, cleanup):
    def undo():
        send(b"c", None)  # the parent signals now, while the undo action runs
        time.sleep(1.0)
        Path(request).write_text("cleaned up")
    cleanup.callback(undo)

serve(handle)
"""


def test_a_signal_during_the_cleanup_waits_for_it(tmp_path, monkeypatch) -> None:
    job = Worker(_module(tmp_path, monkeypatch, "under_fire", CLEANUP_UNDER_FIRE), "fire")
    marker = tmp_path / "marker"
    job.submit(str(marker))
    assert job.take() == (b"c", None)
    job._proc.terminate()  # SIGTERM inside the undo action: held until the stack is closed
    job._proc.wait(30)
    assert marker.read_text() == "cleaned up"
    assert job.returncode == 128 + 15  # and then the worker exits as SIGTERM asks
    job.cancel()
