"""Re-table a finished ``mrsched bench`` directory with issue 23's statistics, without rerunning it.

Usage: ``python benchmarks/paper_stats.py DIR [--merge OTHER] [--margin PCT] [--pair A,B ...]``.

``--merge OTHER`` first appends another bench directory's runs (summary.csv, tasks.parquet, estimates.parquet;
the same scenario, tasks and seeds, other schedulers) to DIR's, and records OTHER's command beside DIR's: a
grid extended by new cells without rerunning the old ones (whose results the pinned-results test holds fixed).

Reads DIR/summary.csv and DIR/tasks.parquet; adds the per-group waiting columns (fairness) to summary.csv if
they are missing (a bench older than them); rewrites tables.md (keeping its run metadata lines), comparisons.csv
(raw and Holm-adjusted p, TOST at ± PCT % with ``--margin``), tables.csv/.tex and the plots; writes ranks.csv
(every single-run ranking and how many seeds show it). The runs themselves are untouched.

A demand-shift bench (its grid.json's scenario has a shift) also gets its phase table (phases.csv, DAPI before and
after the shift, raw and Holm-adjusted p) from tasks.parquet. A directory that recorded no tasks.parquet (the
faults sweeps) is re-tabled from summary.csv alone: tables.md/.csv/.tex and comparisons.csv; the per-task plots,
the fairness columns and ranks stay as recorded, and the script says so.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

from mrsched.bench import fairness, plots, ranks, tables
from mrsched.bench.grid import ExperimentGrid
from mrsched.bench.report import BenchResult, _shift_after, load_outputs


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


def sweep_keys(d: Path, meta: dict[str, str]) -> list[str]:
    """The ``--sweep`` axes of a bench directory: from its grid.json, else from the recorded command."""
    if (d / "grid.json").is_file():
        return list(json.loads((d / "grid.json").read_text()).get("sweep") or {})
    words = meta.get("command", "").split()
    return [w.split("=", 1)[0] for k, w in zip(words, words[1:], strict=False) if k == "--sweep"]


def labelled(frame: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """Each sweep point folded into the planner label, exactly as ``mrsched bench`` tabled it."""
    return ExperimentGrid("", [], [], [], 0, sweep={k: [] for k in keys}).labelled(frame)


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
    has_tasks = (d / "tasks.parquet").is_file()
    res = load_outputs(d) if has_tasks else BenchResult(pd.read_csv(d / "summary.csv"), pd.DataFrame(),
                                                        pd.DataFrame(), wall_s=float("nan"))
    if not has_tasks and args.merge:
        raise SystemExit(f"--merge: {d} has no tasks.parquet to merge into")
    meta = meta_lines((d / "tables.md").read_text()) if (d / "tables.md").is_file() else {}
    keys = sweep_keys(d, meta)
    if keys and args.merge:
        raise SystemExit("--merge: a --sweep bench cannot be merged")
    summary = res.summary
    if has_tasks:  # fairness per run: a sweep's runs are told apart by their point, so compute on the labels
        fair = fairness.with_fairness(labelled(summary, keys), labelled(res.tasks, keys))
        summary = fair.assign(planner=summary["planner"].to_numpy()) if keys else fair
    tasks, est = res.tasks, res.estimates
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
    summary.to_csv(d / "summary.csv", index=False)  # as recorded (planner unlabelled), plus any fairness columns
    pairs = tuple(tuple(p.split(",", 1)) for p in args.pair)
    if args.margin is not None:
        meta["equivalence margin"] = f"± {args.margin:g} % of the other scheduler's mean (TOST)"
    meta["re-tabled by"] = "python benchmarks/paper_stats.py " + " ".join(argv if argv is not None else sys.argv[1:])
    with_paper = not args.no_paper and not keys and (bool((summary["scenario"] == "paper").all())
                                                     if "scenario" in summary else True)
    summary, tasks = labelled(summary, keys), labelled(tasks, keys)
    grid = json.loads((d / "grid.json").read_text()) if (d / "grid.json").is_file() else None
    shift = _shift_after(grid["scenario"], grid.get("overrides") or None) if grid and has_tasks else None
    phases = tables.phase_frame(tasks, shift) if shift is not None else None
    if phases is not None:
        phases.to_csv(d / "phases.csv", index=False)
    (d / "tables.md").write_text(tables.markdown(summary, meta, with_paper=with_paper, margin_pct=args.margin,
                                                 pairs=pairs, phases=phases, after_tasks=shift) + "\n")
    tables.comparisons_frame(summary, margin_pct=args.margin, pairs=pairs).to_csv(d / "comparisons.csv", index=False)
    tables.cells_frame(summary, with_paper=with_paper).to_csv(d / "tables.csv", index=False)
    (d / "tables.tex").write_text(tables.latex(summary, with_paper=with_paper) + "\n")
    plots.plot_tables(summary, d, with_paper=with_paper)
    if not has_tasks:
        print(f"re-tabled {d} from summary.csv alone (no tasks.parquet recorded): tables.md/.csv/.tex, "
              "comparisons.csv, tables.png; per-task plots, fairness columns and ranks left as recorded")
        return 0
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
