"""SQLite storage of the user study: participants, their sessions (one per case) and one row per trial.

A trial is committed (WAL journal, ``synchronous=FULL``) in the moment it ends, so a server killed in
mid-session loses nothing already committed; a restarted server resumes the session at the next trial.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import secrets
import sqlite3
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mrsched.errors import InputError

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS participants (
    id INTEGER PRIMARY KEY,
    label TEXT NOT NULL,
    key TEXT NOT NULL UNIQUE,
    case_order TEXT NOT NULL,
    created REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS sessions (
    id INTEGER PRIMARY KEY,
    participant_id INTEGER NOT NULL REFERENCES participants(id),
    case_no INTEGER NOT NULL CHECK (case_no IN (1, 2, 3)),
    position INTEGER NOT NULL,
    token TEXT NOT NULL UNIQUE,
    seed INTEGER NOT NULL,
    pace REAL,
    status TEXT NOT NULL DEFAULT 'pending',
    started REAL,
    finished REAL,
    UNIQUE (participant_id, case_no)
);
CREATE TABLE IF NOT EXISTS trials (
    session_id INTEGER NOT NULL REFERENCES sessions(id),
    participant_id INTEGER NOT NULL,
    case_no INTEGER NOT NULL,
    trial INTEGER NOT NULL,
    station INTEGER NOT NULL,
    reward REAL NOT NULL,
    start_time REAL NOT NULL,
    press_time REAL NOT NULL,
    completion_time REAL NOT NULL,
    distance INTEGER NOT NULL,
    agent_station INTEGER,
    agent_reward REAL,
    agent_distance INTEGER,
    PRIMARY KEY (session_id, trial)
);
"""

TRIAL_COLUMNS = (
    "participant_id", "participant", "case_no", "trial", "station", "reward", "start_time", "press_time",
    "completion_time", "duration", "distance", "agent_station", "agent_reward", "agent_distance",
)

ORDERS_FULL = list(itertools.permutations((1, 2, 3)))
ORDERS_LATIN = [(1, 2, 3), (2, 3, 1), (3, 1, 2)]


@dataclass(frozen=True)
class Trial:
    session_id: int
    participant_id: int
    case_no: int
    trial: int
    station: int
    reward: float
    start_time: float
    press_time: float
    completion_time: float
    distance: int
    agent_station: int | None = None
    agent_reward: float | None = None
    agent_distance: int | None = None


def parse_order(order: Any, index: int) -> tuple[int, ...]:
    """A case order: an explicit permutation of 1, 2, 3 (list or "2,1,3"), or ``"latin"``/``"full"``:
    counterbalanced by participant ``index`` (a 3×3 Latin square, or all six permutations in turn)."""
    if order is None or order == "":
        order = "full"
    if isinstance(order, str):
        o = order.strip().lower()
        if o in ("latin", "latin-square"):
            return ORDERS_LATIN[index % 3]
        if o in ("full", "counterbalanced", "all"):
            return ORDERS_FULL[index % 6]
        try:
            order = [int(x) for x in o.replace(" ", "").split(",")]
        except ValueError:
            raise InputError(f"case order {order!r}: use 'latin', 'full' or a permutation like 2,1,3") from None
    if not isinstance(order, list | tuple) or sorted(order) != [1, 2, 3] or any(
        isinstance(x, bool) for x in order
    ):
        raise InputError(f"case order {order!r} must be a permutation of 1, 2, 3")
    return tuple(int(x) for x in order)


class StudyStore:
    """One SQLite file; every method is a short transaction (thread-safe through one lock)."""

    def __init__(self, path: str | Path) -> None:
        self.path = str(path)
        try:
            self.conn = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
            self.conn.row_factory = sqlite3.Row
            self.conn.execute("PRAGMA journal_mode=WAL")
            self.conn.execute("PRAGMA synchronous=FULL")
            self.conn.execute("PRAGMA foreign_keys=ON")
            self.conn.executescript(SCHEMA)
        except sqlite3.DatabaseError as e:
            raise InputError(f"not a usable study database: {e}", where=self.path) from None
        self.lock = threading.Lock()

    def close(self) -> None:
        with self.lock:
            self.conn.close()

    def _tx(self, sql: str, params: Sequence[Any] = ()) -> sqlite3.Cursor:
        with self.lock:
            self.conn.execute("BEGIN IMMEDIATE")
            try:
                cur = self.conn.execute(sql, params)
                self.conn.execute("COMMIT")
            except BaseException:
                self.conn.execute("ROLLBACK")
                raise
            return cur

    def _q(self, sql: str, params: Sequence[Any] = ()) -> list[sqlite3.Row]:
        with self.lock:
            return self.conn.execute(sql, params).fetchall()

    # -- meta ------------------------------------------------------------------------------------
    def set_meta(self, key: str, value: Any) -> None:
        self._tx("INSERT OR REPLACE INTO meta(key, value) VALUES (?, ?)", (key, json.dumps(value)))

    def get_meta(self, key: str, default: Any = None) -> Any:
        rows = self._q("SELECT value FROM meta WHERE key = ?", (key,))
        return json.loads(rows[0]["value"]) if rows else default

    # -- participants & sessions -----------------------------------------------------------------
    def create_participant(
        self, label: str | None = None, order: Any = "full", pace: float | None = None,
        seed: int | None = None,
    ) -> dict[str, Any]:
        """A participant with one pending session per case, in the given (or counterbalanced) order."""
        if pace is not None and not (isinstance(pace, int | float) and 0 < pace <= 1000):
            raise InputError(f"pace must be in (0, 1000] cells/s, got {pace!r}")
        if label is not None and (not isinstance(label, str) or len(label) > 100):
            raise InputError("label must be a string of at most 100 characters")
        key = secrets.token_urlsafe(12)
        with self.lock:
            self.conn.execute("BEGIN IMMEDIATE")
            try:
                n = self.conn.execute("SELECT COUNT(*) FROM participants").fetchone()[0]
                cases = parse_order(order, n)
                label = label or f"P{n + 1}"
                pid = self.conn.execute(
                    "INSERT INTO participants(label, key, case_order, created) VALUES (?, ?, ?, ?)",
                    (label, key, ",".join(map(str, cases)), time.time()),
                ).lastrowid
                for pos, case in enumerate(cases):
                    s = (seed * 1000 + pid * 10 + case) if seed is not None else secrets.randbits(62)
                    self.conn.execute(
                        "INSERT INTO sessions(participant_id, case_no, position, token, seed, pace)"
                        " VALUES (?, ?, ?, ?, ?, ?)",
                        (pid, case, pos, secrets.token_hex(8), s, pace),
                    )
                self.conn.execute("COMMIT")
            except BaseException:
                self.conn.execute("ROLLBACK")
                raise
        return self.participant(pid)

    def participant(self, pid: int) -> dict[str, Any]:
        rows = self._q("SELECT * FROM participants WHERE id = ?", (pid,))
        if not rows:
            raise KeyError(pid)
        return self._participant_dict(rows[0])

    def participant_by_key(self, key: str) -> dict[str, Any] | None:
        rows = self._q("SELECT * FROM participants WHERE key = ?", (key,))
        return self._participant_dict(rows[0]) if rows else None

    def _participant_dict(self, row: sqlite3.Row) -> dict[str, Any]:
        sessions = [self._session_dict(s) for s in self._q(
            "SELECT * FROM sessions WHERE participant_id = ? ORDER BY position", (row["id"],))]
        return {
            "participant": row["id"], "label": row["label"], "key": row["key"],
            "case_order": [int(x) for x in row["case_order"].split(",")], "sessions": sessions,
        }

    def _session_dict(self, s: sqlite3.Row) -> dict[str, Any]:
        done = self._q("SELECT COUNT(*) AS n FROM trials WHERE session_id = ?", (s["id"],))[0]["n"]
        return {
            "session": s["id"], "participant": s["participant_id"], "case": s["case_no"],
            "position": s["position"], "token": s["token"], "seed": s["seed"], "pace": s["pace"],
            "status": s["status"], "started": s["started"], "finished": s["finished"], "trials_done": done,
        }

    def session(self, sid: int) -> dict[str, Any] | None:
        rows = self._q("SELECT * FROM sessions WHERE id = ?", (sid,))
        return self._session_dict(rows[0]) if rows else None

    def participants(self) -> list[dict[str, Any]]:
        return [self._participant_dict(r) for r in self._q("SELECT * FROM participants ORDER BY id")]

    def mark_started(self, sid: int, when: float) -> None:
        self._tx("UPDATE sessions SET status = 'running', started = COALESCE(started, ?) WHERE id = ?",
                 (when, sid))

    def mark_finished(self, sid: int, when: float) -> None:
        self._tx("UPDATE sessions SET status = 'complete', finished = ? WHERE id = ?", (when, sid))

    # -- trials ----------------------------------------------------------------------------------
    def add_trial(self, t: Trial) -> None:
        self._tx(
            "INSERT INTO trials VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (t.session_id, t.participant_id, t.case_no, t.trial, t.station, t.reward, t.start_time,
             t.press_time, t.completion_time, t.distance, t.agent_station, t.agent_reward, t.agent_distance),
        )

    def session_trials(self, sid: int) -> list[Trial]:
        return [Trial(**dict(r)) for r in self._q(
            "SELECT * FROM trials WHERE session_id = ? ORDER BY trial", (sid,))]

    def trial_rows(self) -> list[dict[str, Any]]:
        """Every trial with the participant's label and the trial duration (completion − start)."""
        rows = self._q(
            "SELECT t.*, p.label AS participant FROM trials t JOIN participants p ON p.id = t.participant_id"
            " ORDER BY t.participant_id, t.case_no, t.trial")
        out = []
        for r in rows:
            d = dict(r)
            d["duration"] = d["completion_time"] - d["start_time"]
            out.append({k: d[k] for k in TRIAL_COLUMNS})
        return out

    def export_csv(self) -> str:
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(TRIAL_COLUMNS), lineterminator="\n")
        w.writeheader()
        for row in self.trial_rows():
            w.writerow(row)
        return buf.getvalue()
