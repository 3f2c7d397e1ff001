"""Sensitivity of DARTS' margin to the operating point: sweeps of the arrival rate, D1's bay size and Ψ5's size.

Usage: ``python benchmarks/sensitivity.py [--seeds 0-19] [--workers 2] [--out docs/results/sensitivity]``.
Each sweep is one ``mrsched bench --sweep`` call (astar; fcfs, rm, mi, darts), so its tables.md records the
machine and the wall time. Then ``delta_dapi_vs_rho.png`` and ``points.md``/``points.csv``: the paired Δ DAPI
(DARTS − each baseline, 95 % CI) per sweep value against the busiest drop point's measured utilisation ρ.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import pandas as pd

from mrsched.bench.sensitivity import markdown, plot_deltas, sweep_deltas
from mrsched.cli import main
from mrsched.machine import machine_info

D1_BAY = [[24, r] for r in range(3, 9)]  # the paper map's six bay cells of D1, top to bottom
PSI5_PARKING = [[c, 27] for c in range(11, 23, 2)]  # Ψ5's six parking cells (its size)


def _cells(cells: list[list[int]]) -> str:
    return "[" + ",".join(f"[{x},{y}]" for x, y in cells) + "]"


SWEEPS = (
    ("arrival", "task.arrival_rate_per_s", "0.015,0.02,0.025,0.0285", "arrival rate λ (tasks/s)"),
    ("bay", "drops[0].bay", ",".join(_cells(D1_BAY[:k]) for k in (2, 4, 6)), "D1's bay: 2, 4, 6 cells"),
    ("robots", "groups[4].parking", ",".join(_cells(PSI5_PARKING[:k]) for k in (3, 4, 6)), "Ψ5: 3, 4, 6 robots"),
)


def run(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-19")
    ap.add_argument("--tasks", default="200")
    ap.add_argument("--workers", default="2")
    ap.add_argument("--out", type=Path, default=Path("docs/results/sensitivity"))
    ap.add_argument("--only", choices=[s[0] for s in SWEEPS])
    ap.add_argument("--plot-only", action="store_true", help="Redraw from the sweeps already written.")
    args = ap.parse_args(argv)
    timings = []
    for name, key, values, _label in SWEEPS:
        if args.plot_only or (args.only and args.only != name):
            continue
        t0 = time.perf_counter()
        rc = main(["bench", "--planners", "astar", "--schedulers", "fcfs,rm,mi,darts", "--seeds", args.seeds,
                   "--tasks", args.tasks, "--workers", args.workers, "--sweep", f"{key}={values}",
                   "--out", str(args.out / name)])
        if rc:
            return rc
        timings.append((name, key, time.perf_counter() - t0))
    points = {}
    for name, key, _values, label in SWEEPS:
        d = args.out / name
        if (d / "summary.csv").is_file():
            points[label] = sweep_deltas(pd.read_csv(d / "summary.csv"), pd.read_parquet(d / "tasks.parquet"), key)
    if points:
        plot_deltas(points, args.out / "delta_dapi_vs_rho.png")
        pd.concat(points.values(), ignore_index=True).to_csv(args.out / "points.csv", index=False)
        m = ", ".join(f"{k}: {v}" for k, v in machine_info().items())
        old = args.out / "points.md"
        if not timings and old.is_file():  # --plot-only: the runs (and their machine) are the recorded ones
            m = next((ln[len("- **machine**: "):] for ln in old.read_text().splitlines()
                      if ln.startswith("- **machine**: ")), m)
        head = ["# Paired Δ DAPI (DARTS − baseline) per sweep point", "",
                f"astar, {args.tasks} tasks per run; the seeds of each point are the n of its wins column (each "
                "sweep's tables.md gives its command). ρ: the busiest drop point's transfer "
                "time / makespan, mean over the runs of that point. Δ: mean paired difference over seeds with its 95 % "
                "CI; p: paired t-test; p (Holm): p adjusted by Holm–Bonferroni over all tests of that sweep "
                "(each table names its family); wins: seeds where DARTS is lower; MDE: smallest difference the "
                "seeds detect (80 % power, 5 % level).", "",
                "- **machine**: " + m, *(["- **re-tabled by**: python benchmarks/sensitivity.py --plot-only (the "
                                          "recorded runs' summary.csv and tasks.parquet, no new runs)"]
                                         if not timings else []), ""]
        (args.out / "points.md").write_text("\n".join(head) + "\n" + markdown(points) + "\n")
    if timings:
        print("\n| sweep | key | wall (s) |\n|---|---|---:|")
        for name, key, wall in timings:
            print(f"| {name} | {key} | {wall:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(run())
