"""The paper's benchmark with 30 seeds, written to docs/results/: the issue's grid, the paper's other readings,
demand-aware allocation, an ablation and paper-shift.

Usage: ``python benchmarks/paper.py [--seeds 0-29] [--tasks 200] [--out docs/results] [--workers 2] [--only G]``.
Each grid is one ``mrsched bench`` call, so its tables.md records the machine and the wall time:

- ``OUT/``: planners (astar, cbs, ecbs: whatever is registered) × fcfs, rm, mi, darts — the paper's 12 cells;
- ``OUT/variants/``: astar × the other readings (docs/design.md): ``rm:period=observed``, ``darts:scope=drop``,
  ``darts:lookahead=30`` beside today's ``rm`` and ``darts``, and fcfs;
- ``OUT/allocation/``: astar × the four schedulers with ``--allocator demand`` (compare with ``OUT/``, same seeds);
- ``OUT/ablation/``: darts against the full-information estimator (darts-full) and the oracle (true demand);
- ``OUT/shift/``: paper-shift (demand changes after task 100) with the stationary and discounted bandits.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from mrsched.cli import main

GRIDS = (  # (directory, scenario, schedulers, extra bench arguments)
    ("", "paper", "fcfs,rm,mi,darts", ()),
    ("variants", "paper", "fcfs,rm,rm:period=observed,darts,darts:scope=drop,darts:lookahead=30",
     ("--planners", "astar")),
    ("allocation", "paper", "fcfs,rm,mi,darts", ("--allocator", "demand", "--planners", "astar")),
    ("ablation", "paper", "darts,darts-full,oracle", ()),
    ("shift", "paper-shift",
     "fcfs,rm,mi,darts,darts:discount=0.95,darts:discount=0.9,darts-full,darts-full:discount=0.95,oracle", ()),
)


def run(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-29")
    ap.add_argument("--workers", default="2")
    ap.add_argument("--tasks", default="200")
    ap.add_argument("--out", type=Path, default=Path("docs/results"))
    ap.add_argument("--executor", default="local")
    ap.add_argument("--only", choices=[g[0] or "main" for g in GRIDS], help="Run one grid only.")
    args = ap.parse_args(argv)
    timings = []
    for sub, scenario, schedulers, extra in GRIDS:
        if args.only and args.only != (sub or "main"):
            continue
        out = args.out / sub if sub else args.out
        t0 = time.perf_counter()
        rc = main(["bench", "--scenario", scenario, "--schedulers", schedulers, "--seeds", args.seeds,
                   "--tasks", args.tasks, "--executor", args.executor, "--workers", args.workers, *extra,
                   "--out", str(out)])
        if rc:
            return rc
        timings.append((sub or "main", scenario, schedulers, time.perf_counter() - t0))
    print("\n| grid | scenario | schedulers | wall (s) |\n|---|---|---|---:|")
    for name, scenario, schedulers, wall in timings:
        print(f"| {name} | {scenario} | {schedulers} | {wall:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(run())
