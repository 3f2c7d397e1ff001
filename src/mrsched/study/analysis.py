"""Analysis of a study database the way the paper's §IV-C did it.

* Totals per participant and case: total reward, total time (sum of trial durations; a trial lasts from
  the end of the previous trial — or the session start — to its own end, so it includes the participant's
  decision time), total robot travel distance (cells). Only complete sessions count.
* One-way ANOVA (``scipy.stats.f_oneway``) on total reward across cases 1, 2, 3, as in the paper, and a
  repeated-measures ANOVA (``statsmodels`` ``AnovaRM``; participants with all three cases) — the design is
  within-subject, which the one-way test ignores.
* Paired t-tests (``scipy.stats.ttest_rel``) case 1 vs case 2 on total time and total distance, with
  Cohen's d both as d_z = mean(diff) / sd(diff) and d_av = mean(diff) / ((sd₁ + sd₂) / 2); diff = case 1 −
  case 2, so a negative d means case 1 is lower, the paper's sign convention.
* Figures 7 (reward), 8 (time), 9 (distance): bars per participant and case.
"""

from __future__ import annotations

import json
import math
import sqlite3
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mrsched.errors import InputError

CASE_NAMES = {1: "case 1 (independent)", 2: "case 2 (agent assistance)", 3: "case 3 (no robots)"}
MEASURES = {"reward": "total reward", "time": "total time (s)", "distance": "total distance (cells)"}


def load_trials(db: str | Path) -> pd.DataFrame:
    """All trials of a study database (raises InputError for a missing or foreign file)."""
    p = Path(db)
    if not p.is_file():
        raise InputError("no such study database", where=str(db))
    try:
        conn = sqlite3.connect(f"file:{p}?mode=ro", uri=True)
        try:
            df = pd.read_sql_query(
                "SELECT t.*, p.label AS participant FROM trials t JOIN participants p"
                " ON p.id = t.participant_id ORDER BY t.participant_id, t.case_no, t.trial", conn)
            row = conn.execute("SELECT value FROM meta WHERE key = 'config'").fetchone()
        finally:
            conn.close()
    except (sqlite3.DatabaseError, pd.errors.DatabaseError) as e:
        raise InputError(f"not a study database: {e}", where=str(db)) from None
    df.attrs["trials_per_case"] = json.loads(row[0]).get("trials", 15) if row else 15
    return df


def totals(trials: pd.DataFrame, trials_per_case: int | None = None) -> pd.DataFrame:
    """One row per (participant, case) with a complete session: reward, time, distance, trials."""
    n = trials_per_case or trials.attrs.get("trials_per_case", 15)
    if trials.empty:
        return pd.DataFrame(columns=["participant_id", "participant", "case", *MEASURES, "trials"])
    t = trials.assign(duration=trials["completion_time"] - trials["start_time"])
    g = t.groupby(["participant_id", "participant", "case_no"], sort=True)
    out = g.agg(reward=("reward", "sum"), time=("duration", "sum"), distance=("distance", "sum"),
                trials=("trial", "count")).reset_index().rename(columns={"case_no": "case"})
    out = out[out["trials"] >= n].reset_index(drop=True)
    out["distance"] = out["distance"].astype(float)
    return out


def _f(x: Any) -> float | None:
    x = float(x)
    return None if math.isnan(x) or math.isinf(x) else x


def one_way_anova(tot: pd.DataFrame, measure: str = "reward") -> dict[str, Any]:
    from scipy import stats

    groups = [tot.loc[tot["case"] == c, measure].to_numpy() for c in (1, 2, 3)]
    if any(len(g) < 2 for g in groups):
        return {"test": "one-way ANOVA", "measure": measure, "error": "needs >= 2 complete sessions per case"}
    res = stats.f_oneway(*groups)
    k, n = 3, sum(len(g) for g in groups)
    return {"test": "one-way ANOVA", "measure": measure, "F": _f(res.statistic), "p": _f(res.pvalue),
            "df_between": k - 1, "df_within": n - k, "n_per_case": [len(g) for g in groups]}


def rm_anova(tot: pd.DataFrame, measure: str = "reward") -> dict[str, Any]:
    from statsmodels.stats.anova import AnovaRM

    full = tot.groupby("participant_id").filter(lambda g: set(g["case"]) == {1, 2, 3})
    n = full["participant_id"].nunique()
    if n < 2:
        return {"test": "repeated-measures ANOVA", "measure": measure,
                "error": "needs >= 2 participants with all three cases"}
    data = full[["participant_id", "case", measure]].copy()
    data["case"] = data["case"].astype(str)
    try:
        table = AnovaRM(data, measure, "participant_id", within=["case"]).fit().anova_table
    except ValueError as e:
        return {"test": "repeated-measures ANOVA", "measure": measure, "error": str(e)}
    row = table.loc["case"]
    return {"test": "repeated-measures ANOVA", "measure": measure, "F": _f(row["F Value"]),
            "p": _f(row["Pr > F"]), "df_num": _f(row["Num DF"]), "df_den": _f(row["Den DF"]),
            "n_participants": int(n)}


def paired_t(tot: pd.DataFrame, measure: str, a: int = 1, b: int = 2) -> dict[str, Any]:
    """Paired t-test of case ``a`` vs ``b`` with Cohen's d_z and d_av (diff = a − b)."""
    from scipy import stats

    wide = tot.pivot(index="participant_id", columns="case", values=measure)
    if a not in wide or b not in wide:
        pair = pd.DataFrame()
    else:
        pair = wide[[a, b]].dropna()
    n = len(pair)
    head = {"test": f"paired t-test, case {a} vs case {b}", "measure": measure, "n": n}
    if n < 2:
        return head | {"error": "needs >= 2 participants with both cases"}
    x, y = pair[a].to_numpy(float), pair[b].to_numpy(float)
    diff = x - y
    res = stats.ttest_rel(x, y)
    sd_diff = float(np.std(diff, ddof=1))
    sd_av = (float(np.std(x, ddof=1)) + float(np.std(y, ddof=1))) / 2
    mean_diff = float(diff.mean())
    return head | {
        "t": _f(res.statistic), "p": _f(res.pvalue), "df": n - 1,
        f"mean_case{a}": float(x.mean()), f"mean_case{b}": float(y.mean()), "mean_diff": mean_diff,
        "cohens_d_z": _f(mean_diff / sd_diff) if sd_diff > 0 else None,
        "cohens_d_av": _f(mean_diff / sd_av) if sd_av > 0 else None,
    }


def figure(tot: pd.DataFrame, measure: str, cases: tuple[int, ...], title: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(dict.fromkeys(tot.sort_values("participant_id")["participant"]))
    x = np.arange(len(labels))
    width = 0.8 / len(cases)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.8 * len(labels) + 2), 4.0))
    for i, c in enumerate(cases):
        sub = tot[tot["case"] == c].set_index("participant")
        vals = [float(sub.loc[lab, measure]) if lab in sub.index else np.nan for lab in labels]
        ax.bar(x + (i - (len(cases) - 1) / 2) * width, vals, width, label=CASE_NAMES[c])
    ax.set_xticks(x, labels, rotation=30, ha="right")
    ax.set_ylabel(MEASURES[measure])
    ax.set_title(title)
    ax.margins(y=0.2)
    ax.legend(fontsize="small", ncol=len(cases), loc="upper center")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def analyze(db: str | Path, out: str | Path) -> dict[str, Any]:
    """Write ``stats.json``, ``stats.md``, ``totals.csv`` and Figures 7–9 to ``out``; return the stats."""
    trials = load_trials(db)
    tot = totals(trials)
    if tot.empty:
        raise InputError("no complete session in the database: nothing to analyse", where=str(db))
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"cannot create output directory: {e.strerror}", where=str(out)) from None
    stats: dict[str, Any] = {
        "database": Path(db).name,
        "trials_per_case": int(trials.attrs.get("trials_per_case", 15)),
        "participants": int(tot["participant_id"].nunique()),
        "totals": [
            {"participant": r.participant, "participant_id": int(r.participant_id), "case": int(r.case),
             "reward": float(r.reward), "time": float(r.time), "distance": float(r.distance)}
            for r in tot.itertuples()],
        "means_by_case": {
            str(c): {m: _f(tot.loc[tot["case"] == c, m].mean()) for m in MEASURES} for c in (1, 2, 3)},
        "one_way_anova_reward": one_way_anova(tot, "reward"),
        "rm_anova_reward": rm_anova(tot, "reward"),
        "paired_t_time": paired_t(tot, "time"),
        "paired_t_distance": paired_t(tot, "distance"),
    }
    tot.to_csv(out / "totals.csv", index=False)
    (out / "stats.json").write_text(json.dumps(stats, indent=2) + "\n")
    (out / "stats.md").write_text(render_markdown(stats, tot))
    figure(tot, "reward", (1, 2, 3), "Fig. 7: total reward per participant", out / "fig7_reward.png")
    figure(tot, "time", (1, 2, 3), "Fig. 8: total time per participant", out / "fig8_time.png")
    figure(tot, "distance", (1, 2), "Fig. 9: robot travel distance per participant", out / "fig9_distance.png")
    return stats


def _fmt(v: Any, nd: int = 3) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.{nd}g}" if abs(v) < 1e-3 and v != 0 else f"{v:.{nd}f}"
    return str(v)


def render_markdown(stats: dict[str, Any], tot: pd.DataFrame) -> str:
    lines = [
        "# User study: statistics",
        "",
        f"Database `{Path(stats['database']).name}`: {stats['participants']} participants, "
        f"{stats['trials_per_case']} trials per case; only complete sessions are counted.",
        "Time is the sum of trial durations (previous trial's end → this trial's end, decision time "
        "included), in seconds; distance is the tele-operated robot's path length in grid cells.",
        "",
        "## Totals per participant and case",
        "",
        "| participant | case | total reward | total time (s) | total distance |",
        "|---|---|---|---|---|",
    ]
    for r in tot.itertuples():
        lines.append(f"| {r.participant} | {r.case} | {r.reward:.1f} | {r.time:.2f} | {r.distance:.0f} |")
    lines += ["", "## Means by case", "", "| case | reward | time (s) | distance |", "|---|---|---|---|"]
    for c, m in stats["means_by_case"].items():
        lines.append(f"| {c} | {_fmt(m['reward'], 2)} | {_fmt(m['time'], 2)} | {_fmt(m['distance'], 1)} |")
    ow, rm = stats["one_way_anova_reward"], stats["rm_anova_reward"]
    lines += ["", "## Total reward across cases 1, 2, 3", ""]
    if "error" in ow:
        lines.append(f"- One-way ANOVA: {ow['error']}")
    else:
        lines.append(f"- One-way ANOVA (scipy `f_oneway`): F({ow['df_between']}, {ow['df_within']}) = "
                     f"{_fmt(ow['F'])}, p = {_fmt(ow['p'])}")
    if "error" in rm:
        lines.append(f"- Repeated-measures ANOVA: {rm['error']}")
    else:
        lines.append(f"- Repeated-measures ANOVA (statsmodels `AnovaRM`, {rm['n_participants']} participants):"
                     f" F({_fmt(rm['df_num'], 0)}, {_fmt(rm['df_den'], 0)}) = {_fmt(rm['F'])}, "
                     f"p = {_fmt(rm['p'])}")
    lines += ["", "## Case 1 vs case 2 (paired t-tests; diff = case 1 − case 2)", "",
              "| measure | n | mean case 1 | mean case 2 | t | df | p | Cohen's d_z | Cohen's d_av |",
              "|---|---|---|---|---|---|---|---|---|"]
    for key in ("paired_t_time", "paired_t_distance"):
        t = stats[key]
        if "error" in t:
            lines.append(f"| {t['measure']} | {t['n']} | {t['error']} | | | | | | |")
        else:
            lines.append(f"| {t['measure']} | {t['n']} | {_fmt(t['mean_case1'], 2)} | {_fmt(t['mean_case2'], 2)}"
                         f" | {_fmt(t['t'])} | {t['df']} | {_fmt(t['p'])} | {_fmt(t['cohens_d_z'])} |"
                         f" {_fmt(t['cohens_d_av'])} |")
    lines += ["", "d_z = mean(diff) / sd(diff); d_av = mean(diff) / mean(sd₁, sd₂).", "",
              "Figures: `fig7_reward.png`, `fig8_time.png`, `fig9_distance.png`.", ""]
    return "\n".join(lines)
