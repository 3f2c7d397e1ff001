"""Tidy long-format export of a study database for R, JASP and SPSS, with a codebook.

One CSV per unit of observation (trial, questionnaire item, score, participant, session), UTF-8, comma-
separated, a header row, empty cells for missing values, and ``codebook.md`` giving every column's meaning
and unit. The column lists below are the codebook: a file's columns are written in exactly that order.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd

from mrsched.errors import InputError
from mrsched.study.data import StudyData, load

S = "Unix time (s)"
CODEBOOK: dict[str, dict[str, tuple[str, str]]] = {
    "trials.csv": {
        "participant_id": ("participant number in the database", "integer id"),
        "participant": ("participant label given by the operator", "text"),
        "session_id": ("session number in the database", "integer id"),
        "case_no": ("condition: 0 practice, 1 independent, 2 agent assistance, 3 no robots", "category"),
        "practice": ("1 for a practice trial (never analysed), else 0", "0/1"),
        "position": ("place of the session in the participant's order (0 practice, 1–3 cases)", "ordinal"),
        "trial": ("trial number within the session, from 1", "ordinal"),
        "station": ("station pressed (0–4 = A–E)", "category"),
        "station_name": ("name of the station pressed", "text"),
        "reward": ("reward shown to the participant", "points (0–10 by default)"),
        "station_mean": ("hidden mean reward of the chosen station in this session", "points"),
        "regret": ("best station mean of the session minus the chosen station's mean", "points"),
        "start_time": ("trial start: end of the previous trial or session (re)open", S),
        "press_time": ("button press", S),
        "user_arrival_time": ("participant's robot arrived (case 3: the press)", S),
        "agent_arrival_time": ("agent's robot arrived (case 2 only, else empty)", S),
        "completion_time": ("last robot arrived: end of the trial", S),
        "decision_time": ("press_time − start_time", "s"),
        "own_time": ("user_arrival_time − start_time: decision + own robot's drive", "s"),
        "both_time": ("completion_time − start_time: until both robots arrived", "s"),
        "distance": ("participant's robot path length (0 in case 3)", "grid cells"),
        "agent_station": ("station the agent chose (case 2 only)", "category"),
        "agent_reward": ("reward the agent got (case 2 only)", "points"),
        "agent_distance": ("agent's robot path length (case 2 only)", "grid cells"),
        "followed_agent": ("case 2 from trial 2: 1 if the participant pressed the agent's previous station",
                           "0/1, empty otherwise"),
    },
    "answers.csv": {
        "participant_id": ("participant number in the database", "integer id"),
        "participant": ("participant label", "text"),
        "session_id": ("the session the questionnaire followed", "integer id"),
        "case_no": ("condition of that session (1–3)", "category"),
        "position": ("place of that session in the participant's order (1–3)", "ordinal"),
        "instrument": ("questionnaire: tlx (NASA-TLX raw), trust (Jian et al. 2000), sus", "category"),
        "item": ("item id (tlx: mental…frustration; trust: t1–t12; sus: s1–s10)", "category"),
        "value": ("the answer as given (tlx 0–100 step 5; trust 1–7; sus 1–5), not reversed", "scale points"),
        "answered": ("when the questionnaire was submitted", S),
    },
    "scores.csv": {
        "participant_id": ("participant number in the database", "integer id"),
        "participant": ("participant label", "text"),
        "session_id": ("the session the questionnaire followed", "integer id"),
        "case": ("condition of that session (1–3)", "category"),
        "instrument": ("questionnaire", "category"),
        "score": ("raw_tlx, tlx_<subscale>, trust or sus", "category"),
        "value": ("score: raw_tlx mean of 6 (0–100); trust mean with items 1–5 reversed (1–7); sus 0–100",
                  "score points"),
    },
    "participants.csv": {
        "participant_id": ("participant number in the database", "integer id"),
        "participant": ("participant label", "text"),
        "case_order": ("the cases in play order, e.g. 2-3-1", "text"),
        "consent_time": ("when consent was given (empty: not given)", S),
        "age_band": ("age band as answered", "category"),
        "gender": ("gender as answered", "category"),
        "robot_experience": ("prior experience with robots", "ordinal category"),
        "vr_experience": ("prior experience with VR/AR headsets", "ordinal category"),
        "demographics_time": ("when the demographics form was submitted", S),
    },
    "sessions.csv": {
        "session_id": ("session number in the database", "integer id"),
        "participant_id": ("participant number", "integer id"),
        "participant": ("participant label", "text"),
        "case_no": ("condition: 0 practice, 1–3 cases", "category"),
        "position": ("place in the participant's order (0 practice, 1–3)", "ordinal"),
        "seed": ("seed of the session's permutation, rewards and agent", "integer"),
        "pace": ("robot speed set for the session (empty: the server's)", "cells/s"),
        "trials": ("trials in the session", "count"),
        "permutation": ("station i got distribution permutation[i] of the case (space-separated)", "indices"),
        "station_means": ("the session's hidden mean per station A–E (space-separated)", "points"),
        "station_sds": ("the session's hidden sd per station A–E (space-separated)", "points"),
        "status": ("pending, running or complete", "category"),
        "started": ("first opened", S),
        "finished": ("last trial ended", S),
    },
}


def tables(data: StudyData) -> dict[str, pd.DataFrame]:
    """The export's tables, columns in codebook order."""
    t = data.trials.copy()
    names = [s["name"] for s in data.config.get("stations", [])] or list("ABCDE")
    sessions = data.sessions.set_index("id")
    if "position" not in t:
        t = t.join(sessions[["position"]], on="session_id")
    t["station_name"] = [names[int(i)] for i in t["station"]]
    means = {int(i): [r["mean"] for r in json.loads(v)] for i, v in sessions["rewards"].items()}
    t["station_mean"] = [means[int(s)][int(st)] for s, st in zip(t["session_id"], t["station"], strict=True)]
    t = t.sort_values(["participant_id", "position", "trial"])
    prev = t.groupby("session_id")["agent_station"].shift(1)
    t["followed_agent"] = pd.array([pd.NA] * len(t), dtype="Int64")
    m = (t["case_no"] == 2) & prev.notna()
    t.loc[m, "followed_agent"] = (t.loc[m, "station"] == prev[m]).astype(int).to_numpy()
    for col in ("agent_station", "agent_distance"):
        t[col] = t[col].astype("Int64")
    p = data.participants.copy()
    demo = [json.loads(d) if isinstance(d, str) and d else {} for d in p["demographics"]]
    for k in ("age_band", "gender", "robot_experience", "vr_experience"):
        p[k] = [d.get(k) for d in demo]
    p = p.rename(columns={"id": "participant_id", "label": "participant"})
    p["case_order"] = p["case_order"].str.replace(",", "-")
    s = data.sessions.rename(columns={"id": "session_id"}).copy()
    rw = [json.loads(v) for v in s["rewards"]]
    s["permutation"] = [" ".join(map(str, json.loads(v))) for v in s["permutation"]]
    s["station_means"] = [" ".join(f"{r['mean']:g}" for r in x) for x in rw]
    s["station_sds"] = [" ".join(f"{r['sd']:g}" for r in x) for x in rw]
    src = {"trials.csv": t, "answers.csv": data.answers, "scores.csv": data.scores, "participants.csv": p,
           "sessions.csv": s}
    return {name: df[list(CODEBOOK[name])] for name, df in src.items()}


def codebook_markdown() -> str:
    lines = ["# Codebook of the study export", "",
             "Written by `mrsched study export`. Files are UTF-8 CSV with a header row; empty cells are missing "
             "values. Times are Unix seconds (UTC) unless the unit says s (a duration). Practice trials "
             "(`case_no` 0) are included in `trials.csv`, flagged by `practice`, and belong in no analysis.", ""]
    for name, cols in CODEBOOK.items():
        lines += [f"## {name}", "", "| column | meaning | unit |", "|---|---|---|"]
        lines += [f"| `{c}` | {meaning} | {unit} |" for c, (meaning, unit) in cols.items()]
        lines.append("")
    return "\n".join(lines)


def export_texts(db: str | Path) -> dict[str, str]:
    """The export's files as text, {file name: content} (the admin service's answer)."""
    out = {name: df.to_csv(index=False, lineterminator="\n") for name, df in tables(load(db)).items()}
    out["codebook.md"] = codebook_markdown()
    return out


def export(db: str | Path, out: str | Path) -> dict[str, Any]:
    """Write the CSVs and ``codebook.md`` to directory ``out``; returns {file: rows}."""
    data = load(db)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a directory", where=str(out))
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"cannot create output directory: {e.strerror}", where=str(out)) from None
    counts = {}
    for name, df in tables(data).items():
        df.to_csv(out / name, index=False, lineterminator="\n")
        counts[name] = len(df)
    (out / "codebook.md").write_text(codebook_markdown())
    return counts
