"""What recording a run as an MCAP bag costs: wall time with and without the recorder, and the file's size.

Run ``python benchmarks/bag_recording.py [--tasks 200] [--seeds 0,1]``; it prints one row per seed (paper
scenario, A*, DARTS) and the machine it ran on. The recorder writes five topics per simulated second
(docs/rosbridge.md, "MCAP bags"), so its cost grows with simulated time, not with the number of tasks.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from mrsched.live.rosview.bag import record_run
from mrsched.machine import machine_line
from mrsched.sim import SimConfig, Simulation


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--tasks", type=int, default=200)
    ap.add_argument("--seeds", default="0")
    args = ap.parse_args()
    table = Table(title=f"MCAP recording · paper · astar · darts · {args.tasks} tasks")
    for col in ("seed", "sim s", "run (s)", "run + bag (s)", "bag ms / sim s", "messages", "file (MB)"):
        table.add_column(col, justify="right")
    for seed in (int(s) for s in args.seeds.split(",")):
        cfg = SimConfig(scenario="paper", planner="astar", scheduler="darts", tasks=args.tasks, seed=seed)
        t0 = time.perf_counter()
        plain = Simulation(cfg).run()
        t_plain = time.perf_counter() - t0
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / "run.mcap"
            t0 = time.perf_counter()
            rec = record_run(Simulation(cfg), path)
            t_bag = time.perf_counter() - t0
            size = path.stat().st_size
        secs = rec.summary["sim_time_s"] + 1
        assert rec.summary["dapi"] == plain.summary["dapi"]
        table.add_row(str(seed), str(secs), f"{t_plain:.1f}", f"{t_bag:.1f}",
                      f"{(t_bag - t_plain) / secs * 1000:.2f}", f"{secs * 5 + 2}", f"{size / 1e6:.2f}")
    con = Console()
    con.print(table)
    con.print(machine_line())


if __name__ == "__main__":
    main()
