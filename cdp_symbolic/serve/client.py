"""A small Python client of the live API, a goal-following player, and a server process.

What a robot stack, the load bench (``tools/bench_serve.py``) and the tests share:
:class:`ApiClient` speaks the JSON API of docs/live.md over httpx;
:func:`goal_follower` chooses a person's next step the way a person who knows their
recipe might (the legal step most probable under the goal's CC-HTN, first by name on a
tie); :class:`ServerProcess` starts ``cdp serve`` as a real process bound to loopback.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any


class ApiRefused(Exception):
    """A 4xx/5xx reply: its status and the server's ``error`` message."""

    def __init__(self, status: int, error: str) -> None:
        super().__init__(f"{status}: {error}")
        self.status, self.error = status, error


class ApiClient:
    """The JSON API over one httpx connection pool (``base``: ``http://127.0.0.1:PORT``)."""

    def __init__(self, base: str, timeout: float = 120.0) -> None:
        import httpx

        self.http = httpx.Client(base_url=base, timeout=timeout)

    def close(self) -> None:
        self.http.close()

    def _call(self, method: str, path: str, token: str | None = None, body: Any = None) -> dict:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        r = self.http.request(method, path, json=body, headers=headers)
        data = r.json()
        if r.status_code >= 400:
            raise ApiRefused(r.status_code, data.get("error", r.text))
        return data

    def info(self) -> dict:
        return self._call("GET", "/api/info")

    def create(
        self,
        participant: str,
        method: str | None = None,
        goal: str | None = None,
        seed: int | None = None,
    ) -> dict:
        body = {"participant": participant, "method": method, "goal": goal, "seed": seed}
        return self._call(
            "POST", "/api/sessions", body={k: v for k, v in body.items() if v is not None}
        )

    def state(self, sid: str, token: str) -> dict:
        return self._call("GET", f"/api/sessions/{sid}", token)

    def human(self, sid: str, token: str, step: str | None = None, text: str | None = None) -> dict:
        body = {"step": step} if text is None else {"text": text}
        return self._call("POST", f"/api/sessions/{sid}/human", token, body)

    def log(self, sid: str, token: str) -> dict:
        return self._call("GET", f"/api/sessions/{sid}/log", token)


def goal_follower(bank: Any, goal: str, human: str = "human") -> Callable[[dict], str]:
    """A chooser ``state -> step``: the legal step with the largest pi_g(s | D) for the
    done-set D of ``state["done"]`` and the steps of D that ``human`` did (the first by
    name on a tie; any legal step once no step of the goal is left)."""
    g = bank.goals[bank.index(goal)]
    index = bank.vocab.index

    def choose(state: dict) -> str:
        done = mine = 0
        for agent, step in state["done"]:
            if step is not None and step in index:
                done |= 1 << index[step]
                if agent == human:
                    mine |= 1 << index[step]
        scored = [(-g.pi(index[s], done, mine), s) for s in state["legal"] if s in index]
        return min(scored)[1] if scored else state["legal"][0]

    return choose


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class ServerProcess:
    """``cdp serve DOMAIN_DIR --db DB --port P`` as a child process on 127.0.0.1.

    ``start()`` waits until ``/api/info`` answers (or the process dies, or ``timeout``
    passes); ``kill()`` is a SIGKILL; ``stop()`` a SIGTERM, then a SIGKILL."""

    def __init__(
        self,
        domain_dir: str | Path,
        db: str | Path,
        *args: str,
        port: int | None = None,
        log: Path | None = None,
    ) -> None:
        self.port = port or free_port()
        self.db = Path(db)
        self.base = f"http://127.0.0.1:{self.port}"
        root = str(Path(__file__).resolve().parents[2])
        env = {**os.environ, "PYTHONPATH": root + os.pathsep + os.environ.get("PYTHONPATH", "")}
        cmd = [
            sys.executable,
            "-m",
            "cdp_symbolic.cli",
            "serve",
            str(domain_dir),
            "--db",
            str(db),
            "--host",
            "127.0.0.1",
            "--port",
            str(self.port),
            *args,
        ]
        self.log = log
        out = open(log, "ab") if log else subprocess.DEVNULL  # noqa: SIM115 - closed in stop()
        self._out = out
        self.proc = subprocess.Popen(cmd, env=env, stdout=out, stderr=out)

    def start(self, timeout: float = 300.0) -> ServerProcess:
        import httpx

        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.proc.poll() is not None:
                raise RuntimeError(f"cdp serve exited with {self.proc.returncode}")
            try:
                if httpx.get(self.base + "/api/info", timeout=2).status_code == 200:
                    return self
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        self.stop()
        raise RuntimeError(f"cdp serve did not answer within {timeout} s")

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=30)
        self._close()

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=20)
        self._close()

    def _close(self) -> None:
        if self._out is not subprocess.DEVNULL:
            self._out.close()
            self._out = subprocess.DEVNULL

    def __enter__(self) -> ServerProcess:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
