"""Live sessions in SQLite: WAL, a versioned schema, every turn committed at once.

Tables (schema :data:`SCHEMA_VERSION`, kept in ``PRAGMA user_version``):

- ``meta(key, value)``: the domain and the study the database was opened with;
- ``participants(name, idx)``: a participant's 0-based index, in order of arrival;
- ``sessions``: one row per episode (its method, goal, seed, trial, the sha256 of its
  token, never the token);
- ``turns(session_id, idx, agent, step, text, why, proposal, ts)``: primary key
  ``(session_id, idx)``, so a turn is never stored twice;
- ``answers(session_id, item, value, ts)``: the end-of-episode questionnaire.

Every query is parameterised. The connection is shared by the server's threads under
one lock; ``synchronous=FULL``, so a committed turn survives a ``kill -9`` (and a
power cut).
"""

from __future__ import annotations

import hashlib
import hmac
import json
import secrets
import sqlite3
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cdp_symbolic.errors import CdpInputError

SCHEMA_VERSION = 1
APPLICATION_ID = 0x43445053  # "CDPS": a database this toolkit created

_SCHEMA = """
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE participants(name TEXT PRIMARY KEY, idx INTEGER NOT NULL UNIQUE);
CREATE TABLE sessions(
    id TEXT PRIMARY KEY,
    token_sha256 BLOB NOT NULL,
    participant TEXT NOT NULL REFERENCES participants(name),
    kind TEXT NOT NULL,
    domain TEXT NOT NULL,
    method TEXT NOT NULL,
    goal TEXT,
    seed INTEGER NOT NULL,
    trial INTEGER NOT NULL,
    episode INTEGER NOT NULL,
    created REAL NOT NULL,
    finished REAL
);
CREATE INDEX sessions_participant ON sessions(participant);
CREATE TABLE turns(
    session_id TEXT NOT NULL REFERENCES sessions(id),
    idx INTEGER NOT NULL,
    agent TEXT NOT NULL,
    step TEXT,
    text TEXT,
    why TEXT,
    proposal TEXT,
    ts REAL NOT NULL,
    PRIMARY KEY (session_id, idx)
);
CREATE TABLE answers(
    session_id TEXT NOT NULL REFERENCES sessions(id),
    item TEXT NOT NULL,
    value INTEGER NOT NULL,
    ts REAL NOT NULL,
    PRIMARY KEY (session_id, item)
);
"""


@dataclass(frozen=True, slots=True)
class SessionRow:
    id: str
    participant: str
    kind: str
    domain: str
    method: str
    goal: str | None
    seed: int
    trial: int
    episode: int
    created: float
    finished: float | None


@dataclass(frozen=True, slots=True)
class TurnRow:
    idx: int
    agent: str
    step: str | None
    text: str | None
    why: str | None
    proposal: dict[str, Any] | None
    ts: float

    def to_json(self) -> dict[str, Any]:
        return {
            "t": self.idx,
            "agent": self.agent,
            "step": self.step,
            "text": self.text,
            "why": self.why,
            "ts": self.ts,
        }


def new_token() -> str:
    """128 random bits, hex."""
    return secrets.token_hex(16)


def _digest(token: str) -> bytes:
    return hashlib.sha256(token.encode("utf-8", "surrogatepass")).digest()


_COLS = "id, participant, kind, domain, method, goal, seed, trial, episode, created, finished"


class Store:
    """One SQLite database of live sessions (thread-safe; see the module docstring)."""

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        self._lock = threading.Lock()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._db = sqlite3.connect(
                self.path, check_same_thread=False, isolation_level=None, timeout=30
            )
            self._open()
        except sqlite3.DatabaseError as err:
            raise CdpInputError(f"not a sessions database: {err}", path=self.path) from err
        except OSError as err:
            raise CdpInputError(f"cannot open: {err.strerror or err}", path=self.path) from err

    def _open(self) -> None:
        db = self._db
        app = db.execute("PRAGMA application_id").fetchone()[0]
        version = db.execute("PRAGMA user_version").fetchone()[0]
        tables = db.execute("SELECT count(*) FROM sqlite_master").fetchone()[0]
        if tables == 0:
            db.execute("PRAGMA journal_mode=WAL")
            db.execute("BEGIN IMMEDIATE")
            for stmt in filter(str.strip, _SCHEMA.split(";")):
                db.execute(stmt)
            db.execute(f"PRAGMA application_id={APPLICATION_ID}")
            db.execute(f"PRAGMA user_version={SCHEMA_VERSION}")
            db.execute("COMMIT")
        elif app != APPLICATION_ID:
            raise CdpInputError(
                "this SQLite database was not written by cdp serve; refusing to use it",
                path=self.path,
            )
        elif version != SCHEMA_VERSION:
            raise CdpInputError(
                f"sessions schema version {version}; this toolkit reads version {SCHEMA_VERSION}",
                path=self.path,
            )
        db.execute("PRAGMA journal_mode=WAL")
        db.execute("PRAGMA synchronous=FULL")
        db.execute("PRAGMA foreign_keys=ON")

    def close(self) -> None:
        with self._lock:
            self._db.close()

    # -- meta -------------------------------------------------------------------------

    def meta(self) -> dict[str, str]:
        with self._lock:
            return dict(self._db.execute("SELECT key, value FROM meta").fetchall())

    def set_meta(self, values: dict[str, str]) -> None:
        with self._lock, self._tx():
            for k, v in values.items():
                self._db.execute(
                    "INSERT INTO meta(key, value) VALUES (?, ?) "
                    "ON CONFLICT(key) DO UPDATE SET value = excluded.value",
                    (k, v),
                )

    # -- sessions ---------------------------------------------------------------------

    def _tx(self):
        import contextlib

        @contextlib.contextmanager
        def tx() -> Iterator[None]:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                yield
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
            self._db.execute("COMMIT")

        return tx()

    def peek_participant(self, name: str) -> int:
        """The participant's index, or the one :meth:`create` would give them (nothing
        is written)."""
        with self._lock:
            row = self._db.execute(
                "SELECT idx FROM participants WHERE name = ?", (name,)
            ).fetchone()
            if row:
                return int(row[0])
            return int(self._db.execute("SELECT count(*) FROM participants").fetchone()[0])

    def participant_index(self, name: str) -> int:
        """The participant's index, given on first sight (in order of arrival)."""
        with self._lock, self._tx():
            row = self._db.execute(
                "SELECT idx FROM participants WHERE name = ?", (name,)
            ).fetchone()
            if row:
                return int(row[0])
            idx = self._db.execute("SELECT count(*) FROM participants").fetchone()[0]
            self._db.execute("INSERT INTO participants(name, idx) VALUES (?, ?)", (name, idx))
            return int(idx)

    def count_sessions(self, participant: str | None = None, open_only: bool = False) -> int:
        q, params = "SELECT count(*) FROM sessions WHERE 1 = 1", []
        if participant is not None:
            q += " AND participant = ?"
            params.append(participant)
        if open_only:
            q += " AND finished IS NULL"
        with self._lock:
            return int(self._db.execute(q, params).fetchone()[0])

    def create(
        self,
        participant: str,
        kind: str,
        domain: str,
        method: str,
        goal: str | None,
        seed: int,
        trial: int,
        episode: int,
        turns: list[tuple[str, str | None, str | None, str | None, dict | None]] = (),  # type: ignore[assignment]
    ) -> tuple[SessionRow, str]:
        """A new session (and its opening turns, e.g. a robot that moves first) in one
        transaction; returns the row and the token (only its digest is stored)."""
        sid, token, now = secrets.token_hex(16), new_token(), time.time()
        with self._lock, self._tx():
            self._db.execute(  # a new participant joins in the same transaction
                "INSERT OR IGNORE INTO participants(name, idx) "
                "VALUES (?, (SELECT count(*) FROM participants))",
                (participant,),
            )
            self._db.execute(
                f"INSERT INTO sessions({_COLS}, token_sha256) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, NULL, ?)",
                (
                    sid,
                    participant,
                    kind,
                    domain,
                    method,
                    goal,
                    seed,
                    trial,
                    episode,
                    now,
                    _digest(token),
                ),
            )
            for i, t in enumerate(turns, start=1):
                self._insert_turn(sid, i, *t, now)
        return self.session(sid), token  # type: ignore[return-value]

    def session(self, sid: str) -> SessionRow | None:
        with self._lock:
            row = self._db.execute(f"SELECT {_COLS} FROM sessions WHERE id = ?", (sid,)).fetchone()
        return SessionRow(*row) if row else None

    def check_token(self, sid: str, token: str) -> bool:
        """Whether ``token`` is the session's, compared in constant time."""
        with self._lock:
            row = self._db.execute(
                "SELECT token_sha256 FROM sessions WHERE id = ?", (sid,)
            ).fetchone()
        stored = bytes(row[0]) if row else b"\0" * 32
        return hmac.compare_digest(_digest(token), stored) and row is not None

    def sessions(self) -> list[SessionRow]:
        with self._lock:
            rows = self._db.execute(f"SELECT {_COLS} FROM sessions ORDER BY created, id").fetchall()
        return [SessionRow(*r) for r in rows]

    # -- turns ------------------------------------------------------------------------

    def _insert_turn(self, sid, idx, agent, step, text, why, proposal, ts) -> None:
        self._db.execute(
            "INSERT INTO turns(session_id, idx, agent, step, text, why, proposal, ts) "
            "VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
            (
                sid,
                idx,
                agent,
                step,
                text,
                why,
                None if proposal is None else json.dumps(proposal),
                ts,
            ),
        )

    def add_turns(
        self,
        sid: str,
        first: int,
        turns: list[tuple[str, str | None, str | None, str | None, dict | None]],
        finished: bool,
    ) -> None:
        """Append turns ``first, first+1, ...`` and mark the session finished, in one
        transaction (a duplicate index is refused by the primary key)."""
        now = time.time()
        with self._lock, self._tx():
            for i, t in enumerate(turns, start=first):
                self._insert_turn(sid, i, *t, now)
            if finished:
                self._db.execute(
                    "UPDATE sessions SET finished = ? WHERE id = ? AND finished IS NULL",
                    (now, sid),
                )

    def turns(self, sid: str) -> list[TurnRow]:
        with self._lock:
            rows = self._db.execute(
                "SELECT idx, agent, step, text, why, proposal, ts FROM turns "
                "WHERE session_id = ? ORDER BY idx",
                (sid,),
            ).fetchall()
        return [
            TurnRow(i, a, s, t, w, json.loads(p) if p else None, ts)
            for i, a, s, t, w, p, ts in rows
        ]

    # -- questionnaire ----------------------------------------------------------------

    def answer(self, sid: str, answers: dict[str, int]) -> bool:
        """Store the questionnaire once; False if this session already answered."""
        now = time.time()
        with self._lock, self._tx():
            if self._db.execute("SELECT 1 FROM answers WHERE session_id = ?", (sid,)).fetchone():
                return False
            for item, value in answers.items():
                self._db.execute(
                    "INSERT INTO answers(session_id, item, value, ts) VALUES (?, ?, ?, ?)",
                    (sid, item, value, now),
                )
        return True

    def answers(self, sid: str) -> dict[str, int]:
        with self._lock:
            rows = self._db.execute(
                "SELECT item, value FROM answers WHERE session_id = ? ORDER BY item", (sid,)
            ).fetchall()
        return {k: int(v) for k, v in rows}


def open_store(db: Path | str, meta: dict[str, str]) -> Store:
    """Open (or create) the database ``db`` under the output rule (artifacts.py).

    A new database gets a new folder marked as this toolkit's (staged, then renamed
    into place), or joins an empty one; an existing one is used only when its folder
    is marked and lists it, and the file is a sessions database of this schema. An
    unmarked folder that holds anything, the command's inputs and system folders are
    refused, as for every output.
    """
    from cdp_symbolic.artifacts import (
        MARKER,
        OutputRefused,
        check_output,
        current_policy,
        dumps,
        read_marker,
        staged_dir,
        write_file_atomic,
    )

    db = Path(db)
    policy = current_policy()
    policy = type(policy)(policy.command, False, policy.protected, "--db")
    folder = db.parent if db.parent != Path("") else Path(".")
    marker = read_marker(folder) if folder.is_dir() else None
    if marker is not None and db.name in marker.get("files", []) and db.is_file():
        check_output(db, policy, kind="file")  # inputs and system folders, still
        store = Store(db)
    elif db.exists() or (folder.is_dir() and marker is not None):
        raise OutputRefused(
            f"{db} is not a sessions database in a folder cdp serve wrote; name a new folder",
            path="--db",
        )
    else:
        with staged_dir(folder, policy) as tmp:
            Store(tmp / db.name).close()
        # SQLite's own companions (a read-only reader leaves them) are ours too
        marker = read_marker(folder) or {}
        extra = {db.name + "-wal", db.name + "-shm"}
        marker["files"] = sorted(set(marker.get("files", [])) | extra)
        write_file_atomic(folder / MARKER, dumps(marker), checked=True)
        store = Store(db)
    old = store.meta()
    for key, value in meta.items():
        if old.get(key) not in (None, value):
            store.close()
            raise OutputRefused(
                f"{db} holds sessions with {key} {old[key]}, not {value}; name another --db",
                path="--db",
            )
    store.set_meta(meta)
    return store
