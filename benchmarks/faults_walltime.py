"""Wall time per run with delays and breakdowns vs the fault-free run, per planner (issue 10's figure).

Paper scenario, 200 tasks, ``execution.delay_prob=0.1``, ``faults.robot_mtbf_s=3600``,
``faults.robot_mttr_s=300`` against the same seeds without them; each seed's two runs go back to back in one
process, so machine load hits both alike. Prints a table and the machine; writes the figure and a CSV.

Run: ``python benchmarks/faults_walltime.py [--seeds 0-9] [--scheduler darts] [--out docs/results/faults]``.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import time
from pathlib import Path

from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from mrsched.machine import machine_line
from mrsched.sim import SimConfig, Simulation
from mrsched.world.builtin import load_scenario

FAULTS = {"execution.delay_prob": 0.1, "faults.robot_mtbf_s": 3600, "faults.robot_mttr_s": 300}
PLANNERS = ("astar", "cbs", "ecbs")


def seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def one(planner: str, scheduler: str, seed: int, faulty: bool, tasks: int) -> dict:
    sc = load_scenario("paper", FAULTS if faulty else None)
    sim = Simulation(SimConfig(scenario=sc, planner=planner, scheduler=scheduler, tasks=tasks, seed=seed))
    t0 = time.perf_counter()
    res = sim.run()
    s = res.summary
    return {"planner": planner, "scheduler": scheduler, "seed": seed, "faults": int(faulty),
            "wall_s": round(time.perf_counter() - t0, 3), "planner_time_s": s["planner_time_s"],
            "completion_s": s["completion_s"], "robot_faults": s["robot_faults"],
            "delayed_moves": s["delayed_moves"], "blocked_moves": s["blocked_moves"],
            "reallocations": s["reallocations"], "tasks_lost": s["tasks_lost"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--scheduler", default="darts")
    ap.add_argument("--tasks", type=int, default=200)
    ap.add_argument("--out", type=Path, default=Path("docs/results/faults"))
    args = ap.parse_args()
    rows = []
    todo = [(p, s) for p in PLANNERS for s in seeds(args.seeds)]
    with Progress(console=Console(stderr=True)) as bar:
        job = bar.add_task("runs", total=2 * len(todo))
        for planner, seed in todo:
            for faulty in (False, True):
                rows.append(one(planner, args.scheduler, seed, faulty, args.tasks))
                bar.advance(job)
    args.out.mkdir(parents=True, exist_ok=True)
    with (args.out / "walltime.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    table = Table(title=f"wall time per run · paper · {args.scheduler} · {args.tasks} tasks · "
                        "delay 0.1, MTBF 3600 s, MTTR 300 s vs fault-free")
    for col in ("planner", "fault-free median (s)", "faulty median (s)", "ratio of medians", "max paired ratio",
                "faults / run", "blocked moves (faulty)"):
        table.add_column(col, justify="right")
    ratios = {}
    for p in PLANNERS:
        free = {r["seed"]: r for r in rows if r["planner"] == p and not r["faults"]}
        bad = {r["seed"]: r for r in rows if r["planner"] == p and r["faults"]}
        paired = [bad[s]["wall_s"] / free[s]["wall_s"] for s in free]
        m0 = statistics.median(r["wall_s"] for r in free.values())
        m1 = statistics.median(r["wall_s"] for r in bad.values())
        ratios[p] = (m0, m1, paired)
        table.add_row(p, f"{m0:.2f}", f"{m1:.2f}", f"{m1 / m0:.2f}", f"{max(paired):.2f}",
                      f"{statistics.mean(r['robot_faults'] for r in bad.values()):.1f}",
                      str(sum(r["blocked_moves"] for r in bad.values())))
    console = Console()
    console.print(table)
    console.print(machine_line(), highlight=False)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.4))
    for i, p in enumerate(PLANNERS):
        free = [r["wall_s"] for r in rows if r["planner"] == p and not r["faults"]]
        bad = [r["wall_s"] for r in rows if r["planner"] == p and r["faults"]]
        ax.boxplot([free, bad], positions=[3 * i, 3 * i + 1], widths=0.8)
    ax.set_xticks([3 * i + 0.5 for i in range(len(PLANNERS))],
                  [f"{p}\nfault-free | faulty" for p in PLANNERS])
    ax.set_ylim(bottom=0)
    ax.set_ylabel("wall time per run (s)")
    ax.set_title("Wall time per 200-task run: fault-free vs delay 0.1 + breakdowns", fontsize=9)
    fig.tight_layout()
    fig.savefig(args.out / "walltime.png", dpi=120)


if __name__ == "__main__":
    main()
