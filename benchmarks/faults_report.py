"""Summarise a delay or fault-rate sweep of ``mrsched bench`` (summary.csv) for docs/results/faults/.

For each swept value: do the planners differ (paired over seed × scheduler, cbs/ecbs − astar), do cbs/ecbs
ever need a refused move, and does the schedulers' ranking hold (mean Σ DAPI and Σ waiting per planner; DARTS vs
FCFS paired over seeds). Prints markdown.

Run: ``python benchmarks/faults_report.py runs/bench/summary.csv --key execution.delay_prob``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats


def paired(a: pd.Series, b: pd.Series) -> tuple[float, float, float, float]:
    """Mean of a − b with its 95 % t-interval and the paired t-test's p."""
    d = (a - b).to_numpy(dtype=float)
    n = len(d)
    m = float(d.mean())
    if n < 2 or float(d.std(ddof=1)) == 0.0:
        return m, m, m, float("nan")
    half = float(stats.t.ppf(0.975, n - 1) * d.std(ddof=1) / np.sqrt(n))
    return m, m - half, m + half, float(stats.ttest_rel(a, b).pvalue)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("summary", type=Path)
    ap.add_argument("--key", required=True, help="the swept column, e.g. execution.delay_prob")
    args = ap.parse_args()
    df = pd.read_csv(args.summary)
    key = args.key
    values = sorted(df[key].unique())
    out = []
    out.append(f"### Execution counters by planner and {key} (sum over 40 runs: 4 schedulers × 10 seeds)\n")
    out.append(f"| planner | {key} | blocked moves | delayed moves | ADG waits | robot faults | reallocations | "
               "tasks lost | median wall (s) |")
    out.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for p in ("astar", "cbs", "ecbs"):
        for v in values:
            g = df[(df.planner == p) & (df[key] == v)]
            out.append(f"| {p} | {v:g} | {int(g.blocked_moves.sum())} | {int(g.delayed_moves.sum())} | "
                       f"{int(g.adg_waits.sum())} | {int(g.robot_faults.sum())} | {int(g.reallocations.sum())} | "
                       f"{int(g.tasks_lost.sum())} | {g.wall_s.median():.2f} |")
    out.append("")
    out.append("### Do the planners differ? Σ completion (s), cbs/ecbs − astar, paired over seed × scheduler "
               "(n = 40), 95 % CI, paired t-test\n")
    out.append(f"| {key} | astar mean | cbs − astar | p | ecbs − astar | p |")
    out.append("|---:|---:|---:|---:|---:|---:|")
    for v in values:
        g = df[df[key] == v].set_index(["scheduler", "seed"]).sort_index()
        a = g[g.planner == "astar"].completion_s
        cells = [f"{v:g}", f"{a.mean():.0f}"]
        for p in ("cbs", "ecbs"):
            m, lo, hi, pv = paired(g[g.planner == p].completion_s, a)
            cells += [f"{m:+.0f} [{lo:+.0f}, {hi:+.0f}]", f"{pv:.3f}"]
        out.append("| " + " | ".join(cells) + " |")
    out.append("")
    out.append("### Does the schedulers' ranking hold? Mean Σ DAPI (s) over 10 seeds, best first\n")
    out.append(f"| planner | {key} | ranking by Σ DAPI | ranking by Σ waiting | DARTS − FCFS Σ DAPI [95 % CI] | p |")
    out.append("|---|---:|---|---|---:|---:|")
    for p in ("astar", "cbs", "ecbs"):
        for v in values:
            g = df[(df.planner == p) & (df[key] == v)]
            dapi = g.groupby("scheduler").dapi.mean().sort_values()
            wait = g.groupby("scheduler").waiting_s.mean().sort_values()
            d = g[g.scheduler == "darts"].set_index("seed").sort_index().dapi
            f = g[g.scheduler == "fcfs"].set_index("seed").sort_index().dapi
            m, lo, hi, pv = paired(d, f)
            out.append(f"| {p} | {v:g} | {' < '.join(f'{s} {x:.0f}' for s, x in dapi.items())} | "
                       f"{' < '.join(wait.index)} | {m:+.0f} [{lo:+.0f}, {hi:+.0f}] | {pv:.3f} |")
    print("\n".join(out))


if __name__ == "__main__":
    main()
