"""Simulator speed: simulated seconds per wall second on the paper scenario (200 tasks, A*, FCFS).

Run: ``python benchmarks/sim_speed.py [--seeds 5] [--planner astar] [--scheduler fcfs]``. Prints a table and the
machine. Target (issue #2): a whole 200-task run in under 5 s wall on a 2-core machine.
"""

from __future__ import annotations

import argparse
import statistics
import time

from rich.console import Console
from rich.table import Table

from mrsched.machine import machine_line
from mrsched.sim import SimConfig, Simulation


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--tasks", type=int, default=200)
    ap.add_argument("--planner", default="astar")
    ap.add_argument("--scheduler", default="fcfs")
    args = ap.parse_args()
    table = Table(title=f"sim speed · paper · {args.planner} · {args.scheduler} · {args.tasks} tasks")
    for col in ("seed", "sim s", "wall s", "sim s / wall s", "planner s", "steps/s"):
        table.add_column(col, justify="right")
    walls, rates = [], []
    for seed in range(args.seeds):
        sim = Simulation(SimConfig(tasks=args.tasks, seed=seed, planner=args.planner, scheduler=args.scheduler))
        t0 = time.perf_counter()
        res = sim.run()
        wall = time.perf_counter() - t0
        walls.append(wall)
        rates.append(sim.t / wall)
        table.add_row(str(seed), str(sim.t), f"{wall:.3f}", f"{sim.t / wall:,.0f}",
                      f"{res.summary['planner_time_s']:.3f}", f"{sim.t / wall:,.0f}")
    table.add_row("median", "", f"{statistics.median(walls):.3f}", f"{statistics.median(rates):,.0f}", "", "")
    con = Console()
    con.print(table)
    con.print(f"machine: {machine_line()}")
    verdict = "meets" if max(walls) < 5.0 else "MISSES"
    con.print(f"slowest 200-task run {max(walls):.2f} s wall: {verdict} the < 5 s target")


if __name__ == "__main__":
    main()
