"""A sweep's joblib (loky) workers exit soon after the sweep is killed with SIGKILL,
instead of idling for loky's 5-minute timeout (evaluation/sweep_backends.py)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")


def _alive(pid: int) -> bool:
    """Running (a zombie waiting for a reaper is gone for our purpose)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def _children(pid: int) -> list[int]:
    kids = []
    for p in Path("/proc").iterdir():
        if not p.name.isdigit():
            continue
        try:
            stat = (p / "stat").read_text()
            cmd = (p / "cmdline").read_bytes()
        except OSError:
            continue
        if int(stat.rsplit(")", 1)[1].split()[1]) == pid and b"loky" in cmd:
            kids.append(int(p.name))
    return kids


def test_workers_exit_when_the_sweep_is_killed(tmp_path):
    study = tmp_path / "study.yaml"
    study.write_text(  # cells long enough that the workers are busy when the kill comes
        f"seed: 0\ntrials: 400\ndomains:\n  - {ROOT / 'domains' / 'furniture'}\n"
        "grid:\n  method: cdp\n  ties: [order, random]\n"
    )
    cmd = [sys.executable, "-m", "cdp_symbolic.cli", "sweep", str(study)]
    cmd += ["--out", str(tmp_path / "o"), "--workers", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and len(workers) < 2 and proc.poll() is None:
            workers = _children(proc.pid)
            time.sleep(0.2)
        assert workers and proc.poll() is None, "the sweep never started its workers"
        time.sleep(1.0)  # let them take their cells
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and any(_alive(w) for w in workers):
            time.sleep(0.2)
        left = [w for w in workers if _alive(w)]
        assert not left, f"loky workers {left} outlived the killed sweep by 30 s"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for w in workers:  # only the workers this test started, by pid
            if _alive(w):
                os.kill(w, signal.SIGKILL)
