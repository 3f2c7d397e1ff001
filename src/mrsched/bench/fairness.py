"""Who waits: per-group mean, p95 and max waiting of one run and Jain's index over the groups (issue 23).

Computed in the benchmark from the per-task records (waiting = transfer start − arrival in the bay, as the
paper's Table III), so the simulator's metrics stay as they are. Groups are named Ψ1..Ψk as in the task rows.
Jain's index is taken over the groups' mean waiting per task: 1 when every group waits as long, 1/k when one
group does all the waiting. It says nothing about whether the waiting is where DAPI wants it — a demand-aware
scheduler is unfair by design — so it is shown beside DAPI, never instead of it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
import pandas as pd

from mrsched.bench.stats import jain, t_interval

STATS = ("mean", "p95", "max")


def column(stat: str, group: int) -> str:
    """summary.csv column of one group's statistic, e.g. ``wait_p95_psi5``."""
    return f"wait_{stat}_psi{group}"


def run_columns(task_rows: Iterable[dict[str, Any]]) -> dict[str, float]:
    """Per-group mean, p95 and max waiting (s) over the run's transferred tasks, and ``jain_waiting``."""
    by_group: dict[int, list[float]] = {}
    for r in task_rows:
        w = r.get("waiting_s")
        if w is None or (isinstance(w, float) and math.isnan(w)):
            continue
        by_group.setdefault(int(r["group"]), []).append(float(w))
    out: dict[str, float] = {}
    for g in sorted(by_group):
        x = np.asarray(by_group[g])
        out[column("mean", g)] = round(float(x.mean()), 3)
        out[column("p95", g)] = round(float(np.percentile(x, 95)), 3)
        out[column("max", g)] = round(float(x.max()), 3)
    means = [out[column("mean", g)] for g in sorted(by_group)]
    out["jain_waiting"] = round(jain(means), 4) if means else math.nan
    return out


def groups_in(summary: pd.DataFrame) -> list[int]:
    """The group numbers that have fairness columns in ``summary``."""
    return sorted(int(c.rsplit("psi", 1)[1]) for c in summary.columns if c.startswith("wait_mean_psi"))


def fairness_frame(summary: pd.DataFrame) -> pd.DataFrame:
    """One row per planner × scheduler × group: the seeds' mean of each statistic (and of Jain's index)."""
    rows = []
    for (p, s), sub in summary.groupby(["planner", "scheduler"], sort=False):
        j = t_interval(sub["jain_waiting"].dropna().to_numpy()) if "jain_waiting" in sub else None
        for g in groups_in(summary):
            row = {"planner": p, "scheduler": s, "group": g}
            for st in STATS:
                vals = sub[column(st, g)].dropna()
                row[st] = float(vals.mean()) if len(vals) else math.nan
            row["worst_max"] = float(sub[column("max", g)].max())
            row["jain"] = j.mean if j else math.nan
            row["jain_ci"] = j.half_width if j else math.nan
            rows.append(row)
    return pd.DataFrame(rows)


def markdown_lines(summary: pd.DataFrame, order: list[str], name=lambda s: s) -> list[str]:
    """The fairness section of tables.md: per planner, each group's mean / p95 / max waiting and Jain's index."""
    groups = groups_in(summary)
    if not groups or "jain_waiting" not in summary:
        return []
    fr = fairness_frame(summary)
    lines = ["## Fairness: waiting per robot group (s per task)", "",
             "Per run: each group's mean, 95th percentile and maximum waiting over its transferred tasks; cells are "
             "the means over seeds of these, *mean / p95 / max*. Jain: Jain's index over the groups' mean waiting "
             "(1 = every group waits as long, 1/k = one group waits for all), mean ± 95 % CI over seeds. A "
             "demand-aware order is unfair by design; this shows the price.", ""]
    for p in dict.fromkeys(summary["planner"]):
        lines += [f"### {p}", "", "| scheduler | " + " | ".join(f"Ψ{g}" for g in groups) + " | Jain |",
                  "|---|" + "---:|" * (len(groups) + 1)]
        sub = fr[fr["planner"] == p]
        for s in order:
            rs = sub[sub["scheduler"] == s]
            if rs.empty:
                continue
            cells = []
            for g in groups:
                r = rs[rs["group"] == g].iloc[0]
                cells.append(f"{r['mean']:.0f} / {r['p95']:.0f} / {r['max']:.0f}")
            j = rs.iloc[0]
            lines.append(f"| {name(s)} | " + " | ".join(cells) + f" | {j['jain']:.3f} ± {j['jain_ci']:.3f} |")
        lines.append("")
    return lines


def with_fairness(summary: pd.DataFrame, tasks: pd.DataFrame) -> pd.DataFrame:
    """``summary`` with the fairness columns computed from ``tasks`` where it lacks them (an older summary.csv)."""
    if "jain_waiting" in summary or tasks.empty:
        return summary
    keys = ["planner", "scheduler", "seed"]
    rows = [{**dict(zip(keys, k, strict=True)), **run_columns(g.to_dict("records"))}
            for k, g in tasks.groupby(keys, sort=False)]
    return summary.merge(pd.DataFrame(rows), on=keys, how="left")
