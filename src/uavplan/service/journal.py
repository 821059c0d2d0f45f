"""The journal: every request, sortie and event in one SQLite file.

Write-ahead logging with ``synchronous = FULL``: a request is on disk (the WAL fsynced)
before :meth:`Journal.add_request` returns, so the API answers 201 only for requests that
survive a crash or a ``kill -9``. Times are UTC seconds since the Unix epoch on the service's
clock (see :mod:`uavplan.service.clock`).
"""

from __future__ import annotations

import hashlib
import json
import queue
import secrets
import sqlite3
import threading
from collections.abc import Iterable, Iterator, Mapping, Sequence
from concurrent.futures import Future
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

STATUSES = ("queued", "planned", "in_flight", "delivered", "deferred", "cancelled", "failed")
WAITING = ("queued", "planned", "deferred")
"""Statuses of requests not yet flown: they count against an application's queue limit."""
FINAL = ("delivered", "cancelled", "failed")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS requests (
    id TEXT PRIMARY KEY,
    app TEXT NOT NULL,
    idem_key TEXT,
    body_sha256 TEXT NOT NULL,
    lat REAL NOT NULL,
    lon REAL NOT NULL,
    payload_kg REAL NOT NULL,
    deadline REAL NOT NULL,
    service_s REAL NOT NULL,
    ref TEXT,
    status TEXT NOT NULL,
    created REAL NOT NULL,
    updated REAL NOT NULL,
    sortie INTEGER,
    predicted_arrival REAL,
    arrived_at REAL,
    met INTEGER,
    reason TEXT,
    UNIQUE (app, idem_key)
);
CREATE INDEX IF NOT EXISTS requests_app ON requests (app, created);
CREATE INDEX IF NOT EXISTS requests_status ON requests (status);
CREATE TABLE IF NOT EXISTS sorties (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    status TEXT NOT NULL,
    created REAL NOT NULL,
    departure REAL,
    finished REAL,
    latency_ms REAL,
    plan TEXT,
    stops TEXT NOT NULL DEFAULT '[]'
);
CREATE TABLE IF NOT EXISTS events (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    t REAL NOT NULL,
    kind TEXT NOT NULL,
    detail TEXT NOT NULL
);
"""


class JournalError(Exception):
    """A request the journal refuses (the message says why)."""


class QueueFull(JournalError):
    """The application already has its limit of waiting requests."""


class IdempotencyConflict(JournalError):
    """The idempotency key was used before for a different request body."""


def body_digest(fields: Mapping[str, Any]) -> str:
    """SHA-256 of a request's fields (canonical JSON): tells a retry from a different body."""
    text = json.dumps(dict(fields), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class NewItem:
    """One request to store (see :meth:`Journal.add_request` for the fields)."""

    app: str
    fields: Mapping[str, Any]
    now: float
    idem_key: str | None
    max_waiting: int
    digest_fields: Mapping[str, Any] | None = None


class Journal:
    """The SQLite journal. Thread-safe: one connection, one lock."""

    def __init__(self, path: Path) -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(str(path), check_same_thread=False, isolation_level=None)
        self._db.row_factory = sqlite3.Row
        self._lock = threading.RLock()
        with self._lock:
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.execute("PRAGMA busy_timeout=5000")
            self._db.executescript(_SCHEMA)

    def close(self) -> None:
        """Close the file (further calls fail)."""
        with self._lock:
            self._db.close()

    @contextmanager
    def _tx(self) -> Iterator[sqlite3.Connection]:
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                yield self._db
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
            self._db.execute("COMMIT")

    # -- requests ---------------------------------------------------------------------

    def add_request(
        self,
        app: str,
        fields: Mapping[str, Any],
        *,
        now: float,
        idem_key: str | None,
        max_waiting: int,
        digest_fields: Mapping[str, Any] | None = None,
    ) -> tuple[dict[str, Any], bool]:
        """Store a new request (status ``queued``), durably; returns (row, created).

        ``fields``: lat, lon (degrees), payload_kg (kg), deadline (UTC epoch s), service_s (s),
        ref. A known ``idem_key`` of the same application returns the stored request
        (created False) when the body matches, and raises :class:`IdempotencyConflict` when
        it does not (compared on ``digest_fields``, the body as sent, default ``fields``).
        Raises :class:`QueueFull` at the application's limit.
        """
        item = NewItem(app, fields, now, idem_key, max_waiting, digest_fields)
        with self._tx() as db:
            return self._add(db, item)

    def add_many(self, items: Sequence[NewItem]) -> list[tuple[dict[str, Any], bool] | Exception]:
        """Store several requests in ONE transaction (one fsync): the result of each, or the
        :class:`JournalError` that refused it (a refused one writes nothing)."""
        out: list[tuple[dict[str, Any], bool] | Exception] = []
        with self._tx() as db:
            for item in items:
                try:
                    out.append(self._add(db, item))
                except JournalError as exc:
                    out.append(exc)
        return out

    def _add(self, db: sqlite3.Connection, item: NewItem) -> tuple[dict[str, Any], bool]:
        app, fields, now, idem_key = item.app, item.fields, item.now, item.idem_key
        digest = body_digest(fields if item.digest_fields is None else item.digest_fields)
        if idem_key is not None:
            row = db.execute(
                "SELECT * FROM requests WHERE app = ? AND idem_key = ?", (app, idem_key)
            ).fetchone()
            if row is not None:
                if row["body_sha256"] != digest:
                    raise IdempotencyConflict(
                        "Idempotency-Key: already used for a different request"
                    )
                return dict(row), False
        marks = ",".join("?" * len(WAITING))
        (waiting,) = db.execute(
            f"SELECT COUNT(*) FROM requests WHERE app = ? AND status IN ({marks})",
            (app, *WAITING),
        ).fetchone()
        if waiting >= item.max_waiting:
            raise QueueFull(
                f"queue: application {app!r} already has {waiting} requests waiting"
                f" (limit {item.max_waiting})"
            )
        rid = "r_" + secrets.token_hex(8)
        db.execute(
            "INSERT INTO requests (id, app, idem_key, body_sha256, lat, lon, payload_kg,"
            " deadline, service_s, ref, status, created, updated)"
            " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, 'queued', ?, ?)",
            (
                rid,
                app,
                idem_key,
                digest,
                float(fields["lat"]),
                float(fields["lon"]),
                float(fields["payload_kg"]),
                float(fields["deadline"]),
                float(fields.get("service_s", 0.0)),
                fields.get("ref"),
                now,
                now,
            ),
        )
        row = db.execute("SELECT * FROM requests WHERE id = ?", (rid,)).fetchone()
        db.execute(
            "INSERT INTO events (t, kind, detail) VALUES (?, 'request', ?)",
            (now, json.dumps({"request": rid, "app": app})),
        )
        return dict(row), True

    def request(self, rid: str) -> dict[str, Any] | None:
        """One request by id, or None."""
        with self._lock:
            row = self._db.execute("SELECT * FROM requests WHERE id = ?", (rid,)).fetchone()
        return dict(row) if row is not None else None

    def requests(
        self, app: str | None = None, statuses: Iterable[str] | None = None
    ) -> list[dict[str, Any]]:
        """Requests (of ``app``, or all), oldest first, optionally only these statuses."""
        sql = "SELECT * FROM requests"
        where: list[str] = []
        args: list[Any] = []
        if app is not None:
            where.append("app = ?")
            args.append(app)
        if statuses is not None:
            st = tuple(statuses)
            where.append(f"status IN ({','.join('?' * len(st))})")
            args.extend(st)
        if where:
            sql += " WHERE " + " AND ".join(where)
        sql += " ORDER BY created, id"
        with self._lock:
            rows = self._db.execute(sql, args).fetchall()
        return [dict(r) for r in rows]

    def update_requests(
        self, ids: Iterable[str], now: float, only_if: Iterable[str] | None = None, **fields: Any
    ) -> None:
        """Set columns (status, sortie, predicted_arrival, arrived_at, met, reason) of requests;
        with ``only_if``, only of those whose status is one of these."""
        self.update_each(((rid, fields) for rid in ids), now, only_if)

    def update_each(
        self,
        rows: Iterable[tuple[str, Mapping[str, Any]]],
        now: float,
        only_if: Iterable[str] | None = None,
    ) -> None:
        """Set columns per request (each its own), all in one transaction; with ``only_if``,
        a request whose status is not one of these is left as it is (e.g. cancelled)."""
        allowed = {"status", "sortie", "predicted_arrival", "arrived_at", "met", "reason"}
        guard = tuple(only_if) if only_if is not None else ()
        cond = f" AND status IN ({','.join('?' * len(guard))})" if guard else ""
        with self._tx() as db:
            for rid, fields in rows:
                bad = set(fields) - allowed
                if bad:
                    raise ValueError(f"update_requests: unknown column {sorted(bad)[0]!r}")
                sets = "".join(f"{k} = ?, " for k in fields) + "updated = ?"
                db.execute(
                    f"UPDATE requests SET {sets} WHERE id = ?{cond}",
                    (*fields.values(), now, rid, *guard),
                )

    def cancel(self, app: str, rid: str, now: float) -> dict[str, Any] | None:
        """Cancel a request of ``app`` not yet flown; None if it is not this app's.

        Raises :class:`JournalError` when it is already delivered, failed or cancelled.
        """
        with self._tx() as db:
            row = db.execute("SELECT * FROM requests WHERE id = ?", (rid,)).fetchone()
            if row is None or row["app"] != app:
                return None
            if row["status"] in FINAL:
                raise JournalError(f"id: request {rid} is already {row['status']}")
            reason = (
                "cancelled in flight: the remainder of the mission is planned again without"
                " this stop (a parcel on board comes back)"
                if row["status"] == "in_flight"
                else "cancelled by the application"
            )
            db.execute(
                "UPDATE requests SET status = 'cancelled', reason = ?, updated = ? WHERE id = ?",
                (reason, now, rid),
            )
            db.execute(
                "INSERT INTO events (t, kind, detail) VALUES (?, 'cancel', ?)",
                (now, json.dumps({"request": rid, "app": app})),
            )
            out = db.execute("SELECT * FROM requests WHERE id = ?", (rid,)).fetchone()
        return dict(out)

    def recover(self, now: float) -> int:
        """After a restart: planned requests wait again (the plan lived in memory); requests
        of a sortie that was flying are marked failed, their outcome unknown. Returns how
        many requests changed."""
        with self._tx() as db:
            a = db.execute(
                "UPDATE requests SET status = 'queued', sortie = NULL, predicted_arrival = NULL,"
                " updated = ? WHERE status = 'planned'",
                (now,),
            ).rowcount
            b = db.execute(
                "UPDATE requests SET status = 'failed', reason = ?, updated = ?"
                " WHERE status = 'in_flight'",
                ("the service restarted while its sortie flew; outcome unknown", now),
            ).rowcount
            db.execute(
                "UPDATE sorties SET status = 'abandoned', finished = ?"
                " WHERE status IN ('planned', 'uploading', 'in_flight')",
                (now,),
            )
        return int(a) + int(b)

    # -- sorties and events -------------------------------------------------------------

    def new_sortie(self, now: float) -> int:
        """A new sortie record (status ``planned``); returns its id."""
        with self._tx() as db:
            cur = db.execute("INSERT INTO sorties (status, created) VALUES ('planned', ?)", (now,))
            sid = cur.lastrowid
        assert sid is not None
        return int(sid)

    def update_sortie(self, sid: int, **fields: Any) -> None:
        """Set columns of a sortie (status, departure, finished, latency_ms, plan, stops);
        ``plan`` and ``stops`` are stored as JSON."""
        allowed = {"status", "departure", "finished", "latency_ms", "plan", "stops"}
        bad = set(fields) - allowed
        if bad:
            raise ValueError(f"update_sortie: unknown column {sorted(bad)[0]!r}")
        vals = [json.dumps(v) if k in ("plan", "stops") else v for k, v in fields.items()]
        sets = ", ".join(f"{k} = ?" for k in fields)
        with self._tx() as db:
            db.execute(f"UPDATE sorties SET {sets} WHERE id = ?", (*vals, sid))

    def sortie(self, sid: int) -> dict[str, Any] | None:
        """A sortie with ``plan`` and ``stops`` parsed, or None."""
        with self._lock:
            row = self._db.execute("SELECT * FROM sorties WHERE id = ?", (sid,)).fetchone()
        if row is None:
            return None
        d = dict(row)
        d["plan"] = json.loads(d["plan"]) if d["plan"] else None
        d["stops"] = json.loads(d["stops"])
        return d

    def event(self, now: float, kind: str, **detail: Any) -> None:
        """Append an event to the timeline."""
        with self._tx() as db:
            db.execute(
                "INSERT INTO events (t, kind, detail) VALUES (?, ?, ?)",
                (now, kind, json.dumps(detail, default=str)),
            )

    def events(self, since_id: int = 0, limit: int = 1000) -> list[dict[str, Any]]:
        """Events after ``since_id``, oldest first."""
        with self._lock:
            rows = self._db.execute(
                "SELECT * FROM events WHERE id > ? ORDER BY id LIMIT ?", (since_id, limit)
            ).fetchall()
        return [{**dict(r), "detail": json.loads(r["detail"])} for r in rows]


class Intake:
    """Group commit: one writer thread stores whatever requests are waiting in one
    transaction (one fsync) and then answers each; a request's future resolves only after
    its transaction committed."""

    def __init__(self, journal: Journal, batch: int = 256) -> None:
        self.journal = journal
        self.batch = batch
        self._q: queue.Queue[tuple[NewItem, Future[tuple[dict[str, Any], bool]]] | None] = (
            queue.Queue()
        )
        self._thread = threading.Thread(target=self._run, name="journal-intake", daemon=True)
        self._thread.start()

    def submit(self, item: NewItem) -> Future[tuple[dict[str, Any], bool]]:
        """Queue ``item``; the future gives (row, created) or raises the refusal."""
        fut: Future[tuple[dict[str, Any], bool]] = Future()
        self._q.put((item, fut))
        return fut

    def close(self) -> None:
        """Store what is queued, then stop the writer."""
        self._q.put(None)
        self._thread.join(10)

    def _run(self) -> None:
        stop = False
        while not stop:
            first = self._q.get()
            if first is None:
                return
            work = [first]
            while len(work) < self.batch:
                try:
                    nxt = self._q.get_nowait()
                except queue.Empty:
                    break
                if nxt is None:
                    stop = True
                    break
                work.append(nxt)
            try:
                results = self.journal.add_many([item for item, _ in work])
            except Exception as exc:  # the database itself failed: every waiter hears it
                for _, fut in work:
                    fut.set_exception(exc)
                continue
            for (_, fut), res in zip(work, results, strict=True):
                if isinstance(res, Exception):
                    fut.set_exception(res)
                else:
                    fut.set_result(res)
