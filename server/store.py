"""The plan database: user floor plans in one SQLite file that survives restarts.

Plain storage, no validation (the plan service validates before it writes). One connection,
shared by the request threads behind a lock; every write is one ``BEGIN IMMEDIATE``
transaction, and the file is in WAL mode with a busy timeout, so concurrent writers (threads
here, or another process on the same file) are serialised and none is lost.
"""

from __future__ import annotations

import json
import secrets
import sqlite3
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

_SCHEMA = """
CREATE TABLE IF NOT EXISTS plans (
    id       TEXT PRIMARY KEY,
    name     TEXT NOT NULL,
    body     TEXT NOT NULL,
    revision INTEGER NOT NULL,
    created  REAL NOT NULL,
    updated  REAL NOT NULL
)
"""


class StoreFull(Exception):
    """The database holds as many plans as it may."""


@dataclass(frozen=True)
class StoredPlan:
    """One row: the plan's JSON (SPEC §2) and its bookkeeping."""

    id: str
    name: str
    data: dict[str, Any]
    revision: int
    created: float
    updated: float


def new_plan_id() -> str:
    """A fresh id, ``plan-`` and 12 hex digits (never the name of a built-in plan)."""
    return f"plan-{secrets.token_hex(6)}"


class PlanStore:
    """User plans in the SQLite file at ``path`` (parent folders created).

    Raises
    ------
    sqlite3.Error
        The file cannot be opened or is not a database.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(
            self.path, timeout=10.0, isolation_level=None, check_same_thread=False
        )
        with self._lock:
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")
            self._db.execute("PRAGMA busy_timeout=10000")
            self._db.execute(_SCHEMA)

    def close(self) -> None:
        with self._lock:
            self._db.close()

    @contextmanager
    def _write(self) -> Iterator[sqlite3.Connection]:
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                yield self._db
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
            self._db.execute("COMMIT")

    @staticmethod
    def _row(row: tuple[Any, ...]) -> StoredPlan:
        plan_id, name, body, revision, created, updated = row
        return StoredPlan(plan_id, name, json.loads(body), revision, created, updated)

    def list(self) -> list[StoredPlan]:
        """Every plan, oldest first."""
        with self._lock:
            rows = self._db.execute(
                "SELECT id, name, body, revision, created, updated FROM plans ORDER BY created, id"
            ).fetchall()
        return [self._row(r) for r in rows]

    def get(self, plan_id: str) -> StoredPlan | None:
        with self._lock:
            row = self._db.execute(
                "SELECT id, name, body, revision, created, updated FROM plans WHERE id = ?",
                (plan_id,),
            ).fetchone()
        return None if row is None else self._row(row)

    def create(self, data: dict[str, Any], max_plans: int) -> StoredPlan:
        """Store a new plan under a fresh id.

        Raises
        ------
        StoreFull
            ``max_plans`` plans are stored already.
        """
        now = time.time()
        body = json.dumps(data, allow_nan=False)
        name = str(data.get("name", ""))
        with self._write() as db:
            (count,) = db.execute("SELECT COUNT(*) FROM plans").fetchone()
            if count >= max_plans:
                raise StoreFull(f"the database holds its limit of {max_plans} plans")
            while True:
                plan_id = new_plan_id()
                if db.execute("SELECT 1 FROM plans WHERE id = ?", (plan_id,)).fetchone() is None:
                    break
            db.execute(
                "INSERT INTO plans (id, name, body, revision, created, updated) "
                "VALUES (?, ?, ?, 1, ?, ?)",
                (plan_id, name, body, now, now),
            )
        return StoredPlan(plan_id, name, json.loads(body), 1, now, now)

    def replace(self, plan_id: str, data: dict[str, Any]) -> StoredPlan | None:
        """Replace a plan's body (its revision goes up by one); ``None`` if there is none."""
        now = time.time()
        body = json.dumps(data, allow_nan=False)
        name = str(data.get("name", ""))
        with self._write() as db:
            cursor = db.execute(
                "UPDATE plans SET name = ?, body = ?, revision = revision + 1, updated = ? "
                "WHERE id = ? RETURNING id, name, body, revision, created, updated",
                (name, body, now, plan_id),
            )
            row = cursor.fetchone()
        return None if row is None else self._row(row)

    def delete(self, plan_id: str) -> bool:
        """Remove a plan; whether there was one."""
        with self._write() as db:
            cursor = db.execute("DELETE FROM plans WHERE id = ?", (plan_id,))
            return cursor.rowcount > 0
