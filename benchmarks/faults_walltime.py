"""Wall time per run with delays and breakdowns vs the fault-free run, per planner (issue 10's figure).

Paper scenario, 200 tasks, ``execution.delay_prob=0.1``, ``faults.robot_mtbf_s=3600``,
``faults.robot_mttr_s=300`` against the same seeds without them; each seed's two runs go back to back in one
process, so machine load hits both alike; ``--repeat k`` runs each pair k times, alternating, and keeps each run's
fastest time (the least disturbed by other jobs). Prints a table and the machine; writes the figure and a CSV
(``walltime.csv``; with ``--seeds`` other than 0-9 the files get the seed range in their names). Every planner
call is recorded (``Simulation.plan_log``): what triggered it (goal, breakdown, repair, cells, delay, stuck,
deadlock), how many robots, expansions, seconds; the most expensive calls go to ``calls.csv`` and the
expansions per trigger are printed. ``walltime.json`` (same stem) records the machine, the load average at the
start and the end, and the arguments, so the saved CSVs say where they ran. ``--replan all`` runs cbs/ecbs
with a joint search at every call also under faults (the behaviour before incremental re-planning), for
comparison.

Run: ``python benchmarks/faults_walltime.py [--seeds 0-9] [--scheduler darts] [--replan auto|all] [--repeat 3]
[--out docs/results/faults]``.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from mrsched.errors import InputError
from mrsched.machine import machine_info, machine_line
from mrsched.sim import SimConfig, Simulation
from mrsched.world.builtin import load_scenario

FAULTS = {"execution.delay_prob": 0.1, "faults.robot_mtbf_s": 3600, "faults.robot_mttr_s": 300}
PLANNERS = ("astar", "cbs", "ecbs")


def check_args(args: argparse.Namespace) -> list[int]:
    """Every argument checked before anything runs (InputError naming the flag); returns the seeds."""
    from mrsched.bench.grid import parse_seeds
    from mrsched.scheduling import canonical_name

    if args.replot is not None and not args.replot.is_file():
        raise InputError(f"no such CSV file: {args.replot}", where="--replot")
    if args.repeat < 1:
        raise InputError(f"must be a positive integer, got {args.repeat}", where="--repeat")
    if args.tasks < 1:
        raise InputError(f"must be a positive integer, got {args.tasks}", where="--tasks")
    try:
        canonical_name(args.scheduler)
    except InputError as e:
        raise InputError(str(e), where="--scheduler") from None
    if args.out.exists() and not args.out.is_dir():
        raise InputError(f"{args.out} is a file, not a directory", where="--out")
    return parse_seeds(args.seeds)


def write_machine(path: Path, args: argparse.Namespace, load_start: tuple[float, ...]) -> None:
    """``{stem}.json`` beside the CSVs: where and how they were measured (machine, load average, arguments)."""
    info = {"machine": machine_line(), **machine_info(),
            "load_average_start": [round(x, 2) for x in load_start],
            "load_average_end": [round(x, 2) for x in os.getloadavg()],
            "args": {k: str(v) for k, v in vars(args).items() if k != "replot"}}
    path.write_text(json.dumps(info, indent=2) + "\n")


def one(planner: str, scheduler: str, seed: int, faulty: bool, tasks: int, replan: str) -> tuple[dict, list[dict]]:
    sc = load_scenario("paper", FAULTS if faulty else None)
    spec = planner if planner == "astar" or replan == "auto" else f"{planner}:replan={replan}"
    sim = Simulation(SimConfig(scenario=sc, planner=spec, scheduler=scheduler, tasks=tasks, seed=seed))
    sim.plan_log = []
    t0 = time.perf_counter()
    res = sim.run()
    s = res.summary
    row = {"planner": planner, "scheduler": scheduler, "seed": seed, "faults": int(faulty),
           "wall_s": round(time.perf_counter() - t0, 3), "planner_time_s": s["planner_time_s"],
           "planner_calls": s["planner_calls"], "planner_expansions": s["planner_expansions"],
           "fallbacks": s["fallbacks"], "completion_s": s["completion_s"], "robot_faults": s["robot_faults"],
           "delayed_moves": s["delayed_moves"], "blocked_moves": s["blocked_moves"],
           "reallocations": s["reallocations"], "tasks_lost": s["tasks_lost"]}
    calls = [{"planner": planner, "seed": seed, "faults": int(faulty), **c} for c in sim.plan_log]
    return row, calls


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--scheduler", default="darts")
    ap.add_argument("--tasks", type=int, default=200)
    ap.add_argument("--replan", choices=("auto", "all"), default="auto")
    ap.add_argument("--repeat", type=int, default=1, help="run each pair this many times; keep the fastest")
    ap.add_argument("--out", type=Path, default=Path("docs/results/faults"))
    ap.add_argument("--replot", type=Path, help="only redraw the figure of this walltime CSV")
    args = ap.parse_args(argv)
    try:
        seed_list = check_args(args)
    except InputError as e:
        print(f"faults_walltime: error: {e}", file=sys.stderr)
        return 2
    if args.replot:
        replot(args.replot)
        return 0
    load_start = os.getloadavg()
    rows, calls = [], []
    todo = [(p, s) for p in PLANNERS for s in seed_list]
    with Progress(console=Console(stderr=True)) as bar:
        job = bar.add_task("runs", total=2 * len(todo) * args.repeat)
        for planner, seed in todo:
            best: dict[bool, dict] = {}
            for _ in range(args.repeat):  # fault-free and faulty alternate, so load hits both alike
                for faulty in (False, True):
                    row, log = one(planner, args.scheduler, seed, faulty, args.tasks, args.replan)
                    prev = best.get(faulty)
                    if prev is None:
                        best[faulty] = row
                        calls += log
                    else:  # the same run again: only its timings may differ
                        if prev["completion_s"] != row["completion_s"]:
                            raise SystemExit(f"{planner} seed {seed}: a repeated run gave another result")
                        for key in ("wall_s", "planner_time_s"):
                            prev[key] = min(prev[key], row[key])
                    bar.advance(job)
            rows += [best[False], best[True]]
    args.out.mkdir(parents=True, exist_ok=True)
    stem = "walltime" + ("" if args.seeds == "0-9" else f"-seeds{args.seeds}") + (
        "" if args.replan == "auto" else f"-replan-{args.replan}")
    with (args.out / f"{stem}.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    top = sorted(calls, key=lambda c: -c["expanded"])[:30]
    with (args.out / f"{stem}-calls.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(calls[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(top)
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
    per = defaultdict(lambda: [0, 0, 0.0, 0])
    for c in calls:
        if c["faults"]:
            a = per[(c["planner"], c["trigger"])]
            a[0] += 1
            a[1] += c["expanded"]
            a[2] += c["seconds"]
            a[3] += c["fallback"]
    calls_table = Table(title="planner calls in the faulty runs, by trigger (all seeds)")
    for col in ("planner", "trigger", "calls", "expansions", "seconds", "fallbacks", "max expansions / call"):
        calls_table.add_column(col, justify="right")
    for (p, trig), (n, e, sec, fb) in sorted(per.items()):
        mx = max(c["expanded"] for c in calls if c["faults"] and c["planner"] == p and c["trigger"] == trig)
        calls_table.add_row(p, trig, str(n), str(e), f"{sec:.2f}", str(fb), str(mx))
    console.print(calls_table)
    console.print(machine_line(), highlight=False)
    console.print(f"load average {os.getloadavg()[0]:.2f} (start {load_start[0]:.2f})", highlight=False)
    write_machine(args.out / f"{stem}.json", args, load_start)
    plot(rows, args.out / f"{stem}.png")
    return 0


def plot(rows: list[dict], path: Path) -> None:
    """Left: wall time per run, fault-free and faulty, per planner; right: each seed's faulty / fault-free ratio."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(9, 3.4), gridspec_kw={"width_ratios": [3, 2]})
    for i, p in enumerate(PLANNERS):
        free = {r["seed"]: r["wall_s"] for r in rows if r["planner"] == p and not r["faults"]}
        bad = {r["seed"]: r["wall_s"] for r in rows if r["planner"] == p and r["faults"]}
        ax.boxplot([list(free.values()), list(bad.values())], positions=[3 * i, 3 * i + 1], widths=0.8)
        ratios = [bad[s] / free[s] for s in free]
        bx.scatter([i + (k - len(ratios) / 2) * 0.02 for k in range(len(ratios))], ratios, s=12)
    ax.set_xticks([3 * i + 0.5 for i in range(len(PLANNERS))], [f"{p}\nfault-free | faulty" for p in PLANNERS])
    ax.set_ylim(bottom=0)
    ax.set_ylabel("wall time per run (s)")
    ax.set_title("Wall time per 200-task run: fault-free vs delay 0.1 + breakdowns", fontsize=9)
    bx.axhline(2.0, ls="--", lw=1, color="grey")
    bx.axhline(1.0, lw=0.5, color="grey")
    bx.set_xticks(range(len(PLANNERS)), PLANNERS)
    bx.set_ylim(0, max(2.5, max(c.get_offsets()[:, 1].max() for c in bx.collections) + 0.2))
    bx.set_ylabel("faulty / fault-free, per seed")
    bx.set_title("Paired ratio (dashed: 2x)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def replot(csv_path: Path) -> None:
    """Redraw a figure from its CSV (``--replot docs/results/faults/walltime.csv``)."""
    with csv_path.open() as f:
        rows = [{**r, "seed": int(r["seed"]), "faults": int(r["faults"]), "wall_s": float(r["wall_s"])}
                for r in csv.DictReader(f)]
    plot(rows, csv_path.with_suffix(".png"))


if __name__ == "__main__":
    sys.exit(main())
