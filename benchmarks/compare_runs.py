"""Per-instance speed-up between two ``planners.runs.csv`` files of the same MAPF instances (benchmarks/planners.py).

Used to hold today's planners against an older commit's: run that commit's ``benchmarks/planners.py`` in its own
checkout (its ``runs.csv``), then compare a column of each, e.g. this commit's native high level against the older
commit's native engine column::

    python benchmarks/compare_runs.py NEW/planners.runs.csv:high_level=native OLD/planners.runs.csv:engine=native

Prints, per planner and map and overall: the instances both solved (solved, validated, within ``--time-limit``),
the median per-instance speed-up (old runtime / new runtime), and whether every such instance has the same sum of
costs. A missing file or a column that is not in it: one line, exit 2.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
from pathlib import Path

Key = tuple[str, str, str, str]


def load(spec: str) -> tuple[str, dict[Key, dict[str, str]]]:
    """``FILE:COLUMN=VALUE``: the rows of FILE whose COLUMN is VALUE (ablation variants left out), by instance."""
    path, _, sel = spec.rpartition(":")
    col, _, val = sel.partition("=")
    if not path or not val:
        raise SystemExit(f"error: {spec!r}: expected FILE:COLUMN=VALUE")
    if not Path(path).is_file():
        raise SystemExit(f"error: {path}: no such file")
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if rows and col not in rows[0]:
        raise SystemExit(f"error: {path}: no column {col!r} (columns: {', '.join(rows[0])})")
    out = {(r["map"], r["scen"], r["agents"], r["planner"]): r for r in rows
           if r[col] == val and not r.get("variant")}
    return spec, out


def solved(r: dict[str, str], limit: float) -> bool:
    return r["status"] == "solved" and r["valid"] == "True" and float(r["runtime_s"]) <= limit


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("new", help="FILE:COLUMN=VALUE, the faster candidate")
    ap.add_argument("old", help="FILE:COLUMN=VALUE, the reference")
    ap.add_argument("--time-limit", type=float, default=30.0)
    args = ap.parse_args(argv)
    try:
        (_, new), (_, old) = load(args.new), load(args.old)
    except SystemExit as e:
        print(e, file=sys.stderr)
        return 2
    print("| planner | map | instances | solved new / old | both solved | median speed-up old/new | same SoC |")
    print("|---|---|---:|---:|---:|---:|---|")
    for planner in sorted({k[3] for k in new}):
        maps = sorted({k[0] for k in new if k[3] == planner})
        for m in [*maps, "all"]:
            keys = [k for k in new if k[3] == planner and k in old and m in ("all", k[0])]
            both = [k for k in keys if solved(new[k], args.time_limit) and solved(old[k], args.time_limit)]
            ratios = [float(old[k]["runtime_s"]) / max(float(new[k]["runtime_s"]), 1e-6) for k in both]
            same = all(new[k]["sum_of_costs"] == old[k]["sum_of_costs"] for k in both)
            med = f"{statistics.median(ratios):.2f}x" if ratios else "—"
            print(f"| {planner} | {m} | {len(keys)} | {sum(solved(new[k], args.time_limit) for k in keys)} / "
                  f"{sum(solved(old[k], args.time_limit) for k in keys)} | {len(both)} | {med} | {same} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
