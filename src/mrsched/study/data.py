"""A study database as tables (pandas), and the per-trial and per-session measures derived from them.

Reading is read-only and checks the file first: a file that is not a study database (or of an older layout)
gives one line, ``FILE: not a study database``. Practice trials (case 0) are kept in ``trials`` with
``practice = 1``; every analysis helper here leaves them out.
"""

from __future__ import annotations

import json
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mrsched.errors import InputError
from mrsched.study import questionnaires as qn
from mrsched.study.storage import SCHEMA_VERSION, _json_or_none, check_database

MEASURES = {"reward": "total reward", "own_time": "own time (s)", "both_time": "time until both arrived (s)",
            "distance": "total distance (cells)"}


@dataclass
class StudyData:
    """Everything in one database: trials (with times and regret), sessions, participants, answers, scores."""

    trials: pd.DataFrame
    sessions: pd.DataFrame
    participants: pd.DataFrame
    answers: pd.DataFrame
    scores: pd.DataFrame
    config: dict[str, Any]


def _connect(db: str | Path) -> sqlite3.Connection:
    p = Path(db)
    if not p.is_file():
        raise InputError("no such study database", where=str(db))
    try:
        conn = sqlite3.connect(f"file:{p}?mode=ro", uri=True)
        tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if not {"meta", "participants", "sessions", "trials", "answers"} <= tables:
            conn.close()
            raise InputError("not a study database", where=str(db))
        row = conn.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
    except sqlite3.DatabaseError:
        raise InputError("not a study database", where=str(db)) from None
    if row is None or _json_or_none(row[0]) != SCHEMA_VERSION:
        conn.close()
        raise InputError(f"a study database of an older layout (this mrsched reads schema {SCHEMA_VERSION})",
                         where=str(db))
    try:
        check_database(conn, str(db))  # damaged files and wrong-typed values: one line, before any read
    except InputError:
        conn.close()
        raise
    return conn


def load(db: str | Path) -> StudyData:
    """Read every table of ``db``."""
    conn = _connect(db)
    try:
        trials = pd.read_sql_query(
            "SELECT t.*, p.label AS participant FROM trials t JOIN participants p ON p.id = t.participant_id"
            " ORDER BY t.participant_id, t.case_no, t.trial", conn)
        sessions = pd.read_sql_query(
            "SELECT s.*, p.label AS participant FROM sessions s JOIN participants p ON p.id = s.participant_id"
            " ORDER BY s.participant_id, s.position", conn)
        participants = pd.read_sql_query("SELECT * FROM participants ORDER BY id", conn)
        answers = pd.read_sql_query(
            "SELECT a.participant_id, p.label AS participant, a.session_id, s.case_no, s.position, a.instrument,"
            " a.item, a.value, a.answered FROM answers a JOIN participants p ON p.id = a.participant_id"
            " JOIN sessions s ON s.id = a.session_id ORDER BY a.participant_id, s.position, a.instrument, a.rowid",
            conn)
        row = conn.execute("SELECT value FROM meta WHERE key = 'config'").fetchone()
    except (sqlite3.DatabaseError, pd.errors.DatabaseError):
        raise InputError("not a study database", where=str(db)) from None
    finally:
        conn.close()
    config = _json_or_none(row[0]) if row else {}
    if not isinstance(config, dict):
        raise InputError("meta 'config' is not a JSON object", where=str(db))
    trials = trial_times(trials, sessions)
    trials["position"] = trials["session_id"].map(sessions.set_index("id")["position"]).astype("Int64")
    trials.attrs["trials_per_case"] = int(config.get("trials", 15))
    return StudyData(trials, sessions, participants, answers, score_table(answers), config)


def load_trials(db: str | Path) -> pd.DataFrame:
    """All trials of a study database, practice included, with their times and regret."""
    return load(db).trials


def trial_times(trials: pd.DataFrame, sessions: pd.DataFrame | None = None) -> pd.DataFrame:
    """Add per-trial times (s) and, given the sessions, regret against the session's best station mean.

    ``decision_time`` = press − start; ``own_time`` = own robot's arrival − start; ``both_time`` = the last
    robot's arrival − start (= the trial's duration); ``regret`` = max station mean − chosen station's mean.
    """
    t = trials.copy()
    t["decision_time"] = t["press_time"] - t["start_time"]
    t["own_time"] = t["user_arrival_time"] - t["start_time"]
    t["both_time"] = t["completion_time"] - t["start_time"]
    if sessions is not None and t.empty:
        t["regret"] = pd.Series(dtype=float)
    elif sessions is not None:
        means = {int(r.id): [float(x["mean"]) for x in json.loads(r.rewards)] for r in sessions.itertuples()}
        t["regret"] = [max(means[int(s)]) - means[int(s)][int(st)] for s, st in zip(t["session_id"], t["station"],
                                                                                      strict=True)]
    return t


def _complete(trials: pd.DataFrame, n: int | None) -> pd.DataFrame:
    """Trials of complete case sessions only (practice left out)."""
    t = trials[trials["case_no"] > 0]
    if t.empty:
        return t
    per = n or trials.attrs.get("trials_per_case", 15)
    counts = t.groupby(["participant_id", "case_no"])["trial"].transform("count")
    return t[counts >= per]


def totals(trials: pd.DataFrame, trials_per_case: int | None = None) -> pd.DataFrame:
    """One row per (participant, case) with a complete session: reward, own time, both time, distance, trials."""
    cols = ["participant_id", "participant", "case", *MEASURES, "trials"]
    if trials.empty:
        return pd.DataFrame(columns=cols)
    t = trials if "own_time" in trials else trial_times(trials)
    t = _complete(t, trials_per_case)
    if t.empty:
        return pd.DataFrame(columns=cols)
    g = t.groupby(["participant_id", "participant", "case_no"], sort=True)
    extra = {"position": ("position", "first")} if "position" in t else {}
    out = g.agg(reward=("reward", "sum"), own_time=("own_time", "sum"), both_time=("both_time", "sum"),
                distance=("distance", "sum"), trials=("trial", "count"), **extra).reset_index().rename(
        columns={"case_no": "case"})
    out["distance"] = out["distance"].astype(float)
    return out[cols + (["position"] if extra else [])]


def demographics(participants: pd.DataFrame) -> dict[str, dict[str, int]]:
    """Counts per answer of each demographics field (participants who filled in the form)."""
    rows = [json.loads(d) for d in participants["demographics"] if isinstance(d, str) and d]
    out: dict[str, dict[str, int]] = {}
    for k, (_, options) in qn.DEMOGRAPHICS.items():
        out[k] = {o: sum(1 for r in rows if r.get(k) == o) for o in options}
    return out


def follow_rate(trials: pd.DataFrame) -> pd.DataFrame:
    """Per participant: the fraction of case-2 trials (from trial 2 on) in which the participant pressed the
    station the agent had chosen in the trial before."""
    t = _complete(trials, None)
    t = t[t["case_no"] == 2].sort_values(["participant_id", "trial"])
    rows = []
    for (pid, label), g in t.groupby(["participant_id", "participant"]):
        prev = g["agent_station"].shift(1)
        mask = prev.notna()
        n = int(mask.sum())
        k = int((g.loc[mask, "station"] == prev[mask]).sum())
        rows.append({"participant_id": pid, "participant": label, "trials": n, "followed": k,
                     "fraction": k / n if n else np.nan})
    return pd.DataFrame(rows, columns=["participant_id", "participant", "trials", "followed", "fraction"])


def cumulative(trials: pd.DataFrame) -> pd.DataFrame:
    """Cumulative reward and mean regret by trial number, per participant and case (learning curves)."""
    t = _complete(trials, None).sort_values(["participant_id", "case_no", "trial"]).copy()
    t["cum_reward"] = t.groupby(["participant_id", "case_no"])["reward"].cumsum()
    cols = ["participant_id", "participant", "case_no", "trial", "reward", "cum_reward"]
    if "regret" in t:
        t["cum_regret"] = t.groupby(["participant_id", "case_no"])["regret"].cumsum()
        cols += ["regret", "cum_regret"]
    return t[cols].reset_index(drop=True)


def tradeoff(trials: pd.DataFrame) -> pd.DataFrame:
    """Per participant and case: mean reward per trial against mean distance per trial (cells)."""
    t = _complete(trials, None)
    g = t.groupby(["participant_id", "participant", "case_no"])
    out = g.agg(mean_reward=("reward", "mean"), mean_distance=("distance", "mean")).reset_index()
    if "regret" in t:
        out["mean_regret"] = g["regret"].mean().to_numpy()
    return out


def score_table(answers: pd.DataFrame) -> pd.DataFrame:
    """One row per (participant, session, instrument, score name): the questionnaire scores."""
    rows = []
    if not answers.empty:
        for (pid, label, sid, case, inst), g in answers.groupby(
                ["participant_id", "participant", "session_id", "case_no", "instrument"], sort=True):
            q = qn.INSTRUMENTS[inst]
            items = dict(zip(g["item"], g["value"].astype(int), strict=True))
            if set(items) != {i.id for i in q.items}:
                continue  # never happens through the app (all items in one transaction)
            for name, value in qn.score(q, items).items():
                rows.append({"participant_id": pid, "participant": label, "session_id": sid, "case": case,
                             "instrument": inst, "score": name, "value": float(value)})
    return pd.DataFrame(rows, columns=["participant_id", "participant", "session_id", "case", "instrument",
                                       "score", "value"])
