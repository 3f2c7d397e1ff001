"""Calibration of the paper scenario: FCFS + A* over 200 tasks against the paper's per-task averages.

The paper (Tables II–III, FCFS, A*): Σ completion 36982.85 s and Σ waiting 15293.10 s over 200 tasks, i.e.
≈ 185 s and ≈ 76 s per task. Run ``python benchmarks/calibration.py [--rates 0.027,0.0285,0.03]`` to sweep the
arrival rate on the built-in map (10 seeds each) and print per-task means against those targets.
"""

from __future__ import annotations

import argparse
import statistics

from rich.console import Console
from rich.progress import track
from rich.table import Table

from mrsched.machine import machine_line
from mrsched.sim import SimConfig, run
from mrsched.world.builtin import PAPER_ARRIVAL_RATE, paper_scenario

PAPER_COMPLETION = 36982.85 / 200
PAPER_WAITING = 15293.10 / 200


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rates", default=f"{PAPER_ARRIVAL_RATE}")
    ap.add_argument("--seeds", type=int, default=10)
    args = ap.parse_args()
    table = Table(title="calibration · paper map · FCFS + A* · 200 tasks")
    for col in ("rate /s", "mean C (s)", "vs paper", "mean W (s)", "vs paper", "alloc delay", "travel"):
        table.add_column(col, justify="right")
    for rate in (float(r) for r in args.rates.split(",")):
        sc = paper_scenario(rate)
        runs = [run(SimConfig(scenario=sc, tasks=200, seed=s)).summary
                for s in track(range(args.seeds), description=f"rate {rate}")]
        c = statistics.mean(r["mean_completion_s"] for r in runs)
        w = statistics.mean(r["mean_waiting_s"] for r in runs)
        table.add_row(f"{rate:g}", f"{c:.1f}", f"{(c / PAPER_COMPLETION - 1) * 100:+.1f} %", f"{w:.1f}",
                      f"{(w / PAPER_WAITING - 1) * 100:+.1f} %",
                      f"{statistics.mean(r['mean_allocation_delay_s'] for r in runs):.1f}",
                      f"{statistics.mean(r['mean_travel_s'] for r in runs):.1f}")
    con = Console()
    con.print(table)
    con.print(f"paper: C = {PAPER_COMPLETION:.1f} s, W = {PAPER_WAITING:.1f} s per task · machine: {machine_line()}")


if __name__ == "__main__":
    main()
