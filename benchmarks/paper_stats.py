"""Re-table a finished ``mrsched bench`` directory with issue 23's statistics, without rerunning it.

Usage: ``python benchmarks/paper_stats.py DIR [--merge OTHER] [--margin PCT] [--pair A,B ...]``.

``--merge OTHER`` first appends another bench directory's runs (summary.csv, tasks.parquet, estimates.parquet;
the same scenario, tasks and seeds, other schedulers) to DIR's, and records OTHER's command beside DIR's: a
grid extended by new cells without rerunning the old ones (whose results the pinned-results test holds fixed).

Reads DIR/summary.csv and DIR/tasks.parquet; adds the per-group waiting columns (fairness) to summary.csv if
they are missing (a bench older than them); rewrites tables.md (keeping its run metadata lines), comparisons.csv
(raw and Holm-adjusted p, TOST at ± PCT % with ``--margin``), tables.csv/.tex and the plots; writes ranks.csv
(every single-run ranking and how many seeds show it). The runs themselves are untouched.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from mrsched.bench import fairness, plots, ranks, tables
from mrsched.bench.report import load_outputs


def meta_lines(md: str) -> dict[str, str]:
    """The ``- **key**: value`` lines at the top of a tables.md, as a dict."""
    out = {}
    for line in md.splitlines():
        if line.startswith("- **") and "**: " in line:
            k, v = line[4:].split("**: ", 1)
            out[k] = v
        elif line.startswith("## "):
            break
    return out


def run(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path)
    ap.add_argument("--margin", type=float, default=None, help="TOST margin, %% of the other scheduler's mean.")
    ap.add_argument("--pair", action="append", default=[], help="Also compare A − B (labels), e.g. cmu,cmu:known=1.")
    ap.add_argument("--merge", type=Path, action="append", default=[],
                    help="Another bench directory whose runs are appended first (repeatable).")
    ap.add_argument("--no-paper", action="store_true", help="Leave the paper's figures out of Tables II–IV.")
    args = ap.parse_args(argv)
    d: Path = args.dir
    res = load_outputs(d)
    meta = meta_lines((d / "tables.md").read_text()) if (d / "tables.md").is_file() else {}
    summary, tasks, est = fairness.with_fairness(res.summary, res.tasks), res.tasks, res.estimates
    for k, merge in enumerate(args.merge):
        more = load_outputs(merge)
        cells = [set(zip(f["planner"], f["scheduler"], strict=True)) for f in (summary, more.summary)]
        if cells[0] & cells[1]:
            raise SystemExit(f"--merge: both directories ran {', '.join(map(':'.join, sorted(cells[0] & cells[1])))}")
        summary = pd.concat([summary, fairness.with_fairness(more.summary, more.tasks)], ignore_index=True)
        tasks = pd.concat([tasks, more.tasks], ignore_index=True)
        est = pd.concat([est, more.estimates], ignore_index=True)
        other = meta_lines((merge / "tables.md").read_text())
        for key in ("command", "git", "wall time"):
            if key in other:
                meta[f"{key} (merged runs {k + 1})"] = other[key]
    if args.merge:
        tasks.to_parquet(d / "tasks.parquet", index=False)
        if not est.empty:
            est.to_parquet(d / "estimates.parquet", index=False)
    summary.to_csv(d / "summary.csv", index=False)
    pairs = tuple(tuple(p.split(",", 1)) for p in args.pair)
    if args.margin is not None:
        meta["equivalence margin"] = f"± {args.margin:g} % of the other scheduler's mean (TOST)"
    meta["re-tabled by"] = "python benchmarks/paper_stats.py " + " ".join(argv if argv is not None else sys.argv[1:])
    with_paper = not args.no_paper and (bool((summary["scenario"] == "paper").all()) if "scenario" in summary
                                        else True)
    (d / "tables.md").write_text(tables.markdown(summary, meta, with_paper=with_paper, margin_pct=args.margin,
                                                 pairs=pairs) + "\n")
    tables.comparisons_frame(summary, margin_pct=args.margin, pairs=pairs).to_csv(d / "comparisons.csv", index=False)
    tables.cells_frame(summary, with_paper=with_paper).to_csv(d / "tables.csv", index=False)
    (d / "tables.tex").write_text(tables.latex(summary, with_paper=with_paper) + "\n")
    plots.plot_tables(summary, d, with_paper=with_paper)
    plots.plot_waiting_by_group(tasks, d)
    plots.plot_fairness(summary, d)
    counts = ranks.rank_counts(summary)
    if not counts.empty:  # only a grid with the paper's four schedulers ranks them
        counts.to_csv(d / "ranks.csv", index=False)
        ranks.rank_summary(summary).to_csv(d / "ranks_summary.csv", index=False)
    print(f"re-tabled {d}: tables.md/.csv/.tex, comparisons.csv, tables.png, waiting_by_group.png, fairness.png, "
          "ranks.csv, ranks_summary.csv")
    return 0


if __name__ == "__main__":
    sys.exit(run())
