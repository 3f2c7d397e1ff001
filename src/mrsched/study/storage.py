"""SQLite storage of the user study: participants (consent, demographics), sessions, trials, questionnaire items.

A trial is committed (WAL journal, ``synchronous=FULL``) in the moment it ends, so a server killed in
mid-session loses nothing already committed; a restarted server resumes the session at the next trial.
Schema version 2 (``meta.schema_version``); a database of an older layout is refused with one line.
"""

from __future__ import annotations

import csv
import io
import json
import secrets
import sqlite3
import threading
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from mrsched.errors import InputError
from mrsched.study.config import StudyConfig
from mrsched.study.design import ORDERS_FULL, ORDERS_LATIN, parse_order, session_rewards

__all__ = ["ORDERS_FULL", "ORDERS_LATIN", "SCHEMA_VERSION", "StudyStore", "Trial", "parse_order"]

SCHEMA_VERSION = 2

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS participants (
    id INTEGER PRIMARY KEY,
    label TEXT NOT NULL,
    key TEXT NOT NULL UNIQUE,
    case_order TEXT NOT NULL,
    created REAL NOT NULL,
    consent_time REAL,
    demographics TEXT,
    demographics_time REAL
);
CREATE TABLE IF NOT EXISTS sessions (
    id INTEGER PRIMARY KEY,
    participant_id INTEGER NOT NULL REFERENCES participants(id),
    case_no INTEGER NOT NULL CHECK (case_no IN (0, 1, 2, 3)),
    position INTEGER NOT NULL,
    token TEXT NOT NULL UNIQUE,
    seed INTEGER NOT NULL,
    pace REAL,
    trials INTEGER NOT NULL,
    permutation TEXT NOT NULL,
    rewards TEXT NOT NULL,
    status TEXT NOT NULL DEFAULT 'pending',
    started REAL,
    finished REAL,
    UNIQUE (participant_id, case_no)
);
CREATE TABLE IF NOT EXISTS trials (
    session_id INTEGER NOT NULL REFERENCES sessions(id),
    participant_id INTEGER NOT NULL,
    case_no INTEGER NOT NULL,
    practice INTEGER NOT NULL,
    trial INTEGER NOT NULL,
    station INTEGER NOT NULL,
    reward REAL NOT NULL,
    start_time REAL NOT NULL,
    press_time REAL NOT NULL,
    user_arrival_time REAL NOT NULL,
    agent_arrival_time REAL,
    completion_time REAL NOT NULL,
    distance INTEGER NOT NULL,
    agent_station INTEGER,
    agent_reward REAL,
    agent_distance INTEGER,
    PRIMARY KEY (session_id, trial)
);
CREATE TABLE IF NOT EXISTS answers (
    participant_id INTEGER NOT NULL REFERENCES participants(id),
    session_id INTEGER NOT NULL REFERENCES sessions(id),
    instrument TEXT NOT NULL,
    item TEXT NOT NULL,
    value INTEGER NOT NULL,
    answered REAL NOT NULL,
    PRIMARY KEY (participant_id, session_id, instrument, item)
);
"""

TRIAL_COLUMNS = (
    "participant_id", "participant", "session_id", "case_no", "practice", "trial", "station", "reward",
    "start_time", "press_time", "user_arrival_time", "agent_arrival_time", "completion_time", "duration",
    "own_time", "distance", "agent_station", "agent_reward", "agent_distance",
)


@dataclass(frozen=True)
class Trial:
    """One stored trial. Times are Unix seconds; ``completion_time`` is when the last robot arrived."""

    session_id: int
    participant_id: int
    case_no: int
    trial: int
    station: int
    reward: float
    start_time: float
    press_time: float
    user_arrival_time: float
    completion_time: float
    distance: int
    agent_station: int | None = None
    agent_reward: float | None = None
    agent_distance: int | None = None
    agent_arrival_time: float | None = None

    @property
    def practice(self) -> bool:
        return self.case_no == 0


_NOT_JSON = object()


def _json_or_none(text: Any) -> Any:
    try:
        return json.loads(text) if isinstance(text, str | bytes) else None
    except (ValueError, RecursionError):
        return None


def _expected_columns() -> dict[str, dict[str, tuple[str, bool]]]:
    """Each table's columns as SCHEMA declares them: name -> (declared type, NOT NULL)."""
    mem = sqlite3.connect(":memory:")
    try:
        mem.executescript(SCHEMA)
        names = [r[0] for r in mem.execute("SELECT name FROM sqlite_master WHERE type = 'table'")]
        return {t: {r[1]: (r[2].upper(), bool(r[3]) or bool(r[5])) for r in mem.execute(f"PRAGMA table_info({t})")}
                for t in names}
    finally:
        mem.close()


_STORAGE = {"INTEGER": ("integer",), "REAL": ("real", "integer"), "TEXT": ("text",)}
#: JSON columns: (table, column) -> what the decoded value must be.
_JSON_COLUMNS = {("sessions", "permutation"): list, ("sessions", "rewards"): list,
                 ("participants", "demographics"): dict, ("meta", "value"): object}


def check_database(conn: sqlite3.Connection, where: str) -> None:
    """Refuse (one InputError) a study database that is damaged, has other tables or columns than SCHEMA, a value
    of the wrong type or out of range, or a JSON column that does not decode to what the readers expect.

    Run when a database is opened, so that every later read of it meets only the values this module wrote.
    """
    try:
        status = conn.execute("PRAGMA quick_check").fetchone()[0]
        if status != "ok":
            raise InputError(f"damaged study database ({str(status).splitlines()[0][:80]})", where=where)
        found = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        expected = _expected_columns()
        if found != set(expected):
            odd = sorted(found ^ set(expected))
            raise InputError(f"not a study database: tables differ from the layout ({', '.join(odd)[:80]})",
                             where=where)
        for table, cols in expected.items():
            have = {r[1] for r in conn.execute(f"PRAGMA table_info({table})")}
            if have != set(cols):
                odd = sorted(have ^ set(cols))
                raise InputError(f"table {table}: columns differ from the layout ({', '.join(odd)[:80]})",
                                 where=where)
            for col, (decl, not_null) in cols.items():
                allowed = _STORAGE[decl] + (() if not_null else ("null",))
                marks = ", ".join("?" * len(allowed))
                row = conn.execute(f"SELECT rowid, typeof({col}) FROM {table} WHERE typeof({col}) NOT IN ({marks})"
                                   " LIMIT 1", allowed).fetchone()
                if row is not None:
                    raise InputError(f"table {table}, row {row[0]}: {col} is {row[1]}, expected {decl.lower()}",
                                     where=where)
        row = conn.execute("SELECT rowid FROM sessions WHERE case_no NOT IN (0, 1, 2, 3) OR trials < 0"
                           " OR status NOT IN ('pending', 'running', 'complete') LIMIT 1").fetchone()
        if row is not None:
            raise InputError(f"table sessions, row {row[0]}: case, trials or status out of range", where=where)
        for (pid, order) in conn.execute("SELECT id, case_order FROM participants"):
            if not all(x in ("0", "1", "2", "3") for x in order.split(",")):
                raise InputError(f"table participants, row {pid}: case_order {order[:20]!r} is not a list of cases",
                                 where=where)
        for (table, col), kind in _JSON_COLUMNS.items():
            for rowid, text in conn.execute(f"SELECT rowid, {col} FROM {table} WHERE {col} IS NOT NULL"):
                try:
                    value = json.loads(text)
                except (ValueError, RecursionError):
                    value = _NOT_JSON
                if value is _NOT_JSON or not isinstance(value, kind):
                    raise InputError(f"table {table}, row {rowid}: {col} is not the JSON {kind.__name__} it should "
                                     "be", where=where)
                if (table, col) == ("sessions", "permutation") and not all(
                        isinstance(v, int) and not isinstance(v, bool) for v in value):
                    raise InputError(f"table sessions, row {rowid}: permutation is not a list of integers",
                                     where=where)
                if (table, col) == ("sessions", "rewards") and not all(isinstance(v, dict) for v in value):
                    raise InputError(f"table sessions, row {rowid}: rewards is not a list of objects", where=where)
    except sqlite3.DatabaseError:
        raise InputError("not a study database (the file is damaged)", where=where) from None


class StudyStore:
    """One SQLite file; every method is a short transaction (thread-safe through one lock)."""

    def __init__(self, path: str | Path) -> None:
        self.path = str(path)
        try:
            self.conn = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        except sqlite3.DatabaseError:
            raise InputError("cannot open the study database", where=self.path) from None
        try:
            self.conn.row_factory = sqlite3.Row
            self.conn.execute("PRAGMA journal_mode=WAL")
            self.conn.execute("PRAGMA synchronous=FULL")
            self.conn.execute("PRAGMA foreign_keys=ON")
            tables = {r[0] for r in self.conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            if "trials" in tables:
                row = self.conn.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
                if row is None or _json_or_none(row[0]) != SCHEMA_VERSION:
                    shown = str(row[0])[:20] if row else 1
                    raise InputError(f"a study database of an older layout (schema {shown}, "
                                     f"this mrsched writes {SCHEMA_VERSION}); start a new database",
                                     where=self.path)
            if tables:
                check_database(self.conn, self.path)
            self.conn.executescript(SCHEMA)
            self.conn.execute("INSERT OR IGNORE INTO meta(key, value) VALUES ('schema_version', ?)",
                              (json.dumps(SCHEMA_VERSION),))
        except sqlite3.DatabaseError:
            self.conn.close()
            raise InputError("not a study database", where=self.path) from None
        except InputError:
            self.conn.close()
            raise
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
        seed: int | None = None, config: StudyConfig | None = None,
    ) -> dict[str, Any]:
        """A participant with a practice session (if the config has practice trials) and one per case.

        Each session's seed fixes its station permutation and reward draws; both are stored with it.
        """
        cfg = config or StudyConfig()
        if pace is not None and (isinstance(pace, bool) or not (isinstance(pace, int | float) and 0 < pace <= 1000)):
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
                plan = ([(0, 0, cfg.practice_trials)] if cfg.practice_trials else []) + [
                    (case, pos + 1, cfg.trials) for pos, case in enumerate(cases)]
                for case, pos, n_trials in plan:
                    s = (seed * 1000 + pid * 10 + case) if seed is not None else secrets.randbits(62)
                    perm, rewards = session_rewards(cfg, case, s)
                    self.conn.execute(
                        "INSERT INTO sessions(participant_id, case_no, position, token, seed, pace, trials,"
                        " permutation, rewards) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                        (pid, case, pos, secrets.token_hex(8), s, pace, n_trials, json.dumps(perm),
                         json.dumps([asdict(r) for r in rewards])),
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
            "consent_time": row["consent_time"],
            "demographics": json.loads(row["demographics"]) if row["demographics"] else None,
        }

    def _session_dict(self, s: sqlite3.Row) -> dict[str, Any]:
        done = self._q("SELECT COUNT(*) AS n FROM trials WHERE session_id = ?", (s["id"],))[0]["n"]
        return {
            "session": s["id"], "participant": s["participant_id"], "case": s["case_no"],
            "practice": s["case_no"] == 0, "position": s["position"],
            "case_index": s["position"] if s["case_no"] else None, "token": s["token"], "seed": s["seed"],
            "pace": s["pace"], "trials": s["trials"], "permutation": json.loads(s["permutation"]),
            "rewards": json.loads(s["rewards"]), "status": s["status"], "started": s["started"],
            "finished": s["finished"], "trials_done": done,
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

    def set_consent(self, pid: int, when: float) -> None:
        self._tx("UPDATE participants SET consent_time = COALESCE(consent_time, ?) WHERE id = ?", (when, pid))

    def set_demographics(self, pid: int, answers: dict[str, str], when: float) -> None:
        self._tx("UPDATE participants SET demographics = ?, demographics_time = ? WHERE id = ?",
                 (json.dumps(answers), when, pid))

    # -- questionnaires --------------------------------------------------------------------------
    def add_answers(self, pid: int, sid: int, instrument: str, answers: dict[str, int], when: float) -> None:
        """All items of one questionnaire in one transaction (all or nothing)."""
        with self.lock:
            self.conn.execute("BEGIN IMMEDIATE")
            try:
                self.conn.executemany(
                    "INSERT INTO answers(participant_id, session_id, instrument, item, value, answered)"
                    " VALUES (?, ?, ?, ?, ?, ?)",
                    [(pid, sid, instrument, k, v, when) for k, v in answers.items()])
                self.conn.execute("COMMIT")
            except BaseException:
                self.conn.execute("ROLLBACK")
                raise

    def answered(self, pid: int) -> set[tuple[str, int]]:
        """(instrument, session id) of every questionnaire the participant has answered."""
        return {(r["instrument"], r["session_id"]) for r in self._q(
            "SELECT DISTINCT instrument, session_id FROM answers WHERE participant_id = ?", (pid,))}

    # -- trials ----------------------------------------------------------------------------------
    def add_trial(self, t: Trial) -> None:
        self._tx(
            "INSERT INTO trials(session_id, participant_id, case_no, practice, trial, station, reward, start_time,"
            " press_time, user_arrival_time, agent_arrival_time, completion_time, distance, agent_station,"
            " agent_reward, agent_distance) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (t.session_id, t.participant_id, t.case_no, int(t.practice), t.trial, t.station, t.reward,
             t.start_time, t.press_time, t.user_arrival_time, t.agent_arrival_time, t.completion_time,
             t.distance, t.agent_station, t.agent_reward, t.agent_distance),
        )

    def session_trials(self, sid: int) -> list[Trial]:
        rows = self._q("SELECT * FROM trials WHERE session_id = ? ORDER BY trial", (sid,))
        return [Trial(**{k: v for k, v in dict(r).items() if k != "practice"}) for r in rows]

    def trial_rows(self) -> list[dict[str, Any]]:
        """Every trial with the participant's label, its duration (completion − start) and own time."""
        rows = self._q(
            "SELECT t.*, p.label AS participant FROM trials t JOIN participants p ON p.id = t.participant_id"
            " ORDER BY t.participant_id, t.case_no, t.trial")
        out = []
        for r in rows:
            d = dict(r)
            d["duration"] = d["completion_time"] - d["start_time"]
            d["own_time"] = d["user_arrival_time"] - d["start_time"]
            out.append({k: d[k] for k in TRIAL_COLUMNS})
        return out

    def export_csv(self) -> str:
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(TRIAL_COLUMNS), lineterminator="\n")
        w.writeheader()
        for row in self.trial_rows():
            w.writerow(row)
        return buf.getvalue()
