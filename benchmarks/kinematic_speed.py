"""Wall time of a 200-task paper run with the kinematic executor against the grid executor (issue 22).

Run: ``python benchmarks/kinematic_speed.py [--seeds 3] [--planners astar,cbs,ecbs] [--scheduler fcfs]``. Runs
each planner and seed under both executors, one after the other, and prints the wall times, their ratio, the
simulated seconds, the machine and its load average. Target (issue 22): kinematic at most 10x the grid's wall
time.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from rich.console import Console
from rich.table import Table

from mrsched.machine import machine_line
from mrsched.sim import SimConfig, Simulation


def _timed(cfg: SimConfig) -> tuple[float, int, float]:
    sim = Simulation(cfg)
    t0 = time.perf_counter()
    res = sim.run()
    return time.perf_counter() - t0, sim.t, float(res.summary["completion_s"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--tasks", type=int, default=200)
    ap.add_argument("--planners", default="astar,cbs,ecbs")
    ap.add_argument("--scheduler", default="fcfs")
    args = ap.parse_args()
    load_before = os.getloadavg()
    table = Table(title=f"kinematic vs grid executor · paper · {args.scheduler} · {args.tasks} tasks")
    for col in ("planner", "seed", "grid wall s", "kinematic wall s", "ratio", "grid sim s", "kinematic sim s",
                "Σ completion grid", "Σ completion kinematic"):
        table.add_column(col, justify="right")
    ratios = []
    for planner in args.planners.split(","):
        for seed in range(args.seeds):
            base = {"tasks": args.tasks, "seed": seed, "planner": planner, "scheduler": args.scheduler}
            gw, gt, gc = _timed(SimConfig(**base, executor="grid"))
            kw, kt, kc = _timed(SimConfig(**base, executor="kinematic"))
            ratios.append(kw / gw)
            table.add_row(planner, str(seed), f"{gw:.2f}", f"{kw:.2f}", f"{kw / gw:.2f}", str(gt), str(kt),
                          f"{gc:,.0f}", f"{kc:,.0f}")
    table.add_row("median", "", "", "", f"{statistics.median(ratios):.2f}", "", "", "", "")
    con = Console(width=160)
    con.print(table)
    load_after = os.getloadavg()
    con.print(f"machine: {machine_line()}")
    con.print(f"load average (1, 5, 15 min): before {load_before[0]:.2f} {load_before[1]:.2f} {load_before[2]:.2f}, "
              f"after {load_after[0]:.2f} {load_after[1]:.2f} {load_after[2]:.2f}")
    verdict = "meets" if max(ratios) <= 10.0 else "MISSES"
    con.print(f"largest kinematic/grid wall-time ratio {max(ratios):.2f}: {verdict} the <= 10x target")


if __name__ == "__main__":
    main()
