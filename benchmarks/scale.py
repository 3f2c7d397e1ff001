"""Scale benchmark: robots × planners × schedulers on generated warehouse-20-40-10-2-1 scenarios (issue 11).

Run: ``python benchmarks/scale.py --map warehouse-20-40-10-2-1.map [--robots 20,50,100,200,500]
[--planners pibt,wecbs] [--schedulers fcfs,darts]
[--tasks 400] [--seeds 0] [--max-robots wecbs=200,astar=100] [--executor local|ray] [--address auto]
[--workers N] [--congestion] [--out docs/results/scale]``; the closed loop:
``python benchmarks/scale.py --map warehouse-20-40-10-2-1.map --closed [--robots 1000,2000] [--sim-seconds 300]``.

Each robot count gets one scenario from ``mrsched scenario generate`` (10 pickup points, 10 drop points, the
busiest drop point at utilisation 0.8, seed 0), written to ``OUT/scenarios/``. Every cell runs in a fresh
process (a Ray task with ``max_calls=1`` on a cluster), so its peak resident memory is its own. Writes
``summary.csv``, ``scale.md`` (the table and the machine) and log-log plots ``speed.png``, ``memory.png``,
``completion.png`` and ``dapi.png``. Timings depend on the machine's load: the table records the load average.

``--closed``: every robot busy (``arrival = "closed"``, docs/scenarios.md). Each robot count gets a generated
scenario with 10 pickup points, 50 drop points of 20 bay cells, a 5 s transfer and a 2 s load (the rate set
``--load-by fleet``, unused by a closed run); each planner × scheduler cell runs ``--sim-seconds`` simulated
seconds in a fresh process and reports the setup time, the robots that moved per step (mean), simulated
seconds per wall second over the steps, tasks done, the planner calls, fallbacks, fallback share and planner
seconds (the simulation's counters) and peak memory, into ``closed.md`` and ``closed.csv``.
"""

from __future__ import annotations

import argparse
import os
import resource
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

import pandas as pd
from rich.console import Console
from rich.progress import Progress

from mrsched.bench.executors import check_executor
from mrsched.machine import machine_line

COLUMNS = ["robots", "planner", "scheduler", "seed", "tasks", "tasks_done", "throughput_per_h", "mean_completion_s",
           "mean_dapi", "dapi", "fallbacks", "planner_calls", "fallback_share", "fallback_reasons", "collisions",
           "sim_time_s", "wall_s", "sim_per_wall", "peak_rss_mb", "load_1min"]


def make_scenario(robots: int, out_dir: Path, map_file: Path, congestion: bool = False) -> Path:
    """Generate (once) the scenario for ``robots`` robots; the same arguments always write the same file.

    ``congestion``: two shared loading cells per pickup point and four queue cells per drop point
    (``hold = "queue"``), so robots queue at the stations.
    """
    from mrsched.world.generate import GenerateRequest, generate_scenario

    path = out_dir / f"warehouse-20-40-10-2-1-n{robots}{'-queues' if congestion else ''}.toml"
    extra = {"loading_cells": 2, "hold": "queue", "queue_cells": 4} if congestion else {}
    text = generate_scenario(GenerateRequest(map_file=map_file, robots=robots, pickups=10, drops=10, seed=0,
                                             **extra), path)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
    return path


def scale_cell(cell: dict[str, Any]) -> dict[str, Any]:
    """Simulate one cell in this (fresh) process; the summary row with the peak memory of the process."""
    from mrsched.sim import SimConfig, Simulation

    sim = Simulation(SimConfig(scenario=cell["scenario"], planner=cell["planner"], scheduler=cell["scheduler"],
                               tasks=cell["tasks"], seed=cell["seed"]))
    t0 = time.perf_counter()
    res = sim.run()
    wall = time.perf_counter() - t0
    s = res.summary
    calls = max(1, int(s["planner_calls"]))
    row = {k: s.get(k) for k in COLUMNS if k in s}
    row.update(robots=cell["robots"], planner=cell["planner"], scheduler=cell["scheduler"], seed=cell["seed"],
               tasks=cell["tasks"], wall_s=round(wall, 3), sim_per_wall=round(s["sim_time_s"] / wall, 2),
               fallback_share=round(s["fallbacks"] / calls, 4), fallback_reasons=fallback_reasons(sim.planner),
               peak_rss_mb=round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
               load_1min=round(os.getloadavg()[0], 2))
    return row


CLOSED_COLUMNS = ["robots", "planner", "scheduler", "seed", "setup_s", "sim_s", "wall_s", "sim_per_wall",
                  "moving_mean", "busy_mean", "tasks_done", "planner_calls", "fallbacks", "fallback_share",
                  "fallback_reasons", "planner_s", "peak_rss_mb", "load_1min"]


def fallback_reasons(planner: object) -> str:
    """The planner's fallbacks by what ended the search (``fallback_reasons``, e.g. ``expansion_budget=16``), one
    ``reason=count`` per reason, most frequent first; ``-`` for none, ``n/a`` for a planner that does not count them."""
    reasons = getattr(planner, "fallback_reasons", None)
    if reasons is None:
        return "n/a"
    return " ".join(f"{k}={v}" for k, v in sorted(reasons.items(), key=lambda kv: (-kv[1], kv[0]))) or "-"


def make_closed_scenario(robots: int, out_dir: Path, map_file: Path) -> Path:
    """Generate (once) the closed-loop scenario for ``robots`` robots (the same arguments, the same file)."""
    from mrsched.world.generate import GenerateRequest, generate_scenario

    path = out_dir / f"warehouse-20-40-10-2-1-n{robots}-closed.toml"
    text = generate_scenario(GenerateRequest(map_file=map_file, robots=robots, pickups=10, drops=50, bay=20,
                                             service_time_s=5, load_time_s=2, seed=0, load_by="fleet",
                                             arrival="closed"), path)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
    return path


def closed_cell(cell: dict[str, Any]) -> dict[str, Any]:
    """Run one closed-loop cell for ``sim_s`` simulated seconds in this (fresh) process."""
    from mrsched.sim import SimConfig, Simulation

    t0 = time.perf_counter()
    sim = Simulation(SimConfig(scenario=cell["scenario"], planner=cell["planner"], scheduler=cell["scheduler"],
                               tasks=cell["tasks"], seed=cell["seed"]))
    setup = time.perf_counter() - t0
    fl = sim.fleet
    moved = busy = 0
    t1 = time.perf_counter()
    for _ in range(cell["sim_s"]):
        before = fl.pos[:]
        if not sim.step():
            break
        moved += sum(a != b for a, b in zip(before, fl.pos, strict=True))
        busy += sum(k >= 0 for k in fl.cur_task)
    wall = time.perf_counter() - t1
    steps = max(1, sim.t)
    c = sim.counters()  # the simulation's own planner counters (sim/view.py RunCounters)
    return {"robots": cell["robots"], "planner": cell["planner"], "scheduler": cell["scheduler"],
            "seed": cell["seed"], "setup_s": round(setup, 2), "sim_s": sim.t, "wall_s": round(wall, 2),
            "sim_per_wall": round(sim.t / wall, 2), "moving_mean": round(moved / steps, 1),
            "busy_mean": round(busy / steps, 1), "tasks_done": sim.done, "planner_calls": c.planner_calls,
            "fallbacks": c.fallbacks, "fallback_share": round(c.fallbacks / max(1, c.planner_calls), 4),
            "fallback_reasons": fallback_reasons(sim.planner),
            "planner_s": round(c.planner_time_s, 2),
            "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
            "load_1min": round(os.getloadavg()[0], 2)}


def run_cells(cells: list[dict[str, Any]], executor: str, workers: int, address: str | None,
              on_done, fn=scale_cell) -> list[dict[str, Any]]:  # type: ignore[no-untyped-def]
    """Every cell in its own process: local pool (one task per child) or Ray tasks (``max_calls=1``)."""
    out: list[dict[str, Any]] = []
    if executor == "ray":
        import ray

        if not ray.is_initialized():
            ray.init(address=address, num_cpus=None if address else workers, include_dashboard=False,
                     log_to_driver=False)
        remote = ray.remote(num_cpus=1, max_calls=1)(fn)
        pending = [remote.remote(c) for c in cells]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                out.append(ray.get(ref))
                on_done(out[-1])
        return out
    with ProcessPoolExecutor(max_workers=workers, max_tasks_per_child=1) as pool:
        futs = {pool.submit(fn, c) for c in cells}
        while futs:
            done, futs = wait(futs, return_when=FIRST_COMPLETED)
            for f in done:
                out.append(f.result())
                on_done(out[-1])
    return out


def markdown_table(df: pd.DataFrame) -> str:
    """A GitHub markdown table of ``df``."""
    head = "| " + " | ".join(df.columns) + " |"
    rule = "|" + "|".join("---:" for _ in df.columns) + "|"
    body = ["| " + " | ".join(str(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join([head, rule, *body])


def plots(df: pd.DataFrame, out: Path) -> list[Path]:
    """Log-log plots against the number of robots: speed, peak memory, mean completion, DAPI."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    made = []
    for col, name, label in (("sim_per_wall", "speed.png", "simulated s per wall s"),
                             ("peak_rss_mb", "memory.png", "peak resident memory (MB)"),
                             ("mean_completion_s", "completion.png", "mean task completion (s)"),
                             ("mean_dapi", "dapi.png", "mean DAPI")):
        fig, ax = plt.subplots(figsize=(6, 4))
        for (planner, sched), g in df.groupby(["planner", "scheduler"]):
            g = g.groupby("robots")[col].mean().reset_index()
            ax.plot(g["robots"], g[col], marker="o", label=f"{planner} · {sched}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("robots")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / name, dpi=120)
        plt.close(fig)
        made.append(out / name)
    return made


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robots", default="20,50,100,200,500")
    ap.add_argument("--planners", default="pibt,wecbs")
    ap.add_argument("--schedulers", default="fcfs,darts")
    ap.add_argument("--tasks", type=int, default=400)
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--max-robots", default=None,
                    help="skip larger counts for slow planners, e.g. wecbs=200 (default wecbs=200,astar=100,ecbs=100,"
                         "cbs=50; --closed: none)")
    ap.add_argument("--congestion", action="store_true",
                    help="shared loading cells (2 per pickup point) and drop-point queues (4 cells, hold = queue)")
    ap.add_argument("--executor", default="local")
    ap.add_argument("--address", default=None)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--map", type=Path, required=True, help="warehouse-20-40-10-2-1.map (MovingAI)")
    ap.add_argument("--out", type=Path, default=Path("docs/results/scale"))
    ap.add_argument("--closed", action="store_true",
                    help="the closed-loop rows: every robot busy, --sim-seconds per cell (default robots 1000, "
                         "planner pibt, scheduler darts)")
    ap.add_argument("--sim-seconds", type=int, default=300, help="simulated seconds per closed-loop cell")
    args = ap.parse_args()
    workers = check_executor(args.executor, args.workers, args.address)
    if args.closed:
        closed_main(args, workers)
        return
    limits = _limits(args.max_robots or "wecbs=200,astar=100,ecbs=100,cbs=50")
    robots = [int(r) for r in args.robots.split(",")]
    (args.out / "scenarios").mkdir(parents=True, exist_ok=True)
    scen = {n: make_scenario(n, args.out / "scenarios", args.map, args.congestion) for n in robots}
    cells = [{"robots": n, "scenario": str(scen[n]), "planner": p, "scheduler": s, "seed": int(seed),
              "tasks": args.tasks}
             for n in robots for p in args.planners.split(",") if _allowed(p, n, limits)
             for s in args.schedulers.split(",") for seed in args.seeds.split(",")]
    cells.sort(key=lambda c: -c["robots"])  # the longest first, so the pool ends evenly
    con = Console()
    rows: list[dict[str, Any]] = []
    with Progress(console=con) as prog:
        bar = prog.add_task(f"{len(cells)} runs", total=len(cells))
        rows = run_cells(cells, args.executor, workers, args.address, lambda _r: prog.advance(bar))
    df = pd.DataFrame(rows)[COLUMNS].sort_values(["planner", "scheduler", "robots", "seed"])
    df.to_csv(args.out / "summary.csv", index=False)
    made = plots(df, args.out)
    table = markdown_table(df)
    text = (f"# Scale benchmark\n\n`python benchmarks/scale.py --map {args.map.name} --robots {args.robots} "
            f"--planners {args.planners} "
            f"--schedulers {args.schedulers} --tasks {args.tasks} --seeds {args.seeds}"
            f"{' --congestion' if args.congestion else ''}`\n\n"
            f"machine: {machine_line()}; {workers} worker(s); load_1min is the 1-minute load average when the "
            f"run ended (2 cores, shared).\n\n{table}\n")
    (args.out / "scale.md").write_text(text)
    con.print(table)
    con.print(f"machine: {machine_line()}")
    con.print("wrote " + ", ".join(str(p) for p in [args.out / "summary.csv", args.out / "scale.md", *made]))


def _limits(text: str) -> dict[str, int]:
    """``"wecbs=200,ecbs=100"`` -> the largest robot count per planner (a planner spec such as
    ``ecbs:replan=changed`` is limited by its name, ``ecbs``)."""
    return {k: int(v) for k, v in (kv.rsplit("=", 1) for kv in text.split(",") if kv)}


def _allowed(planner: str, robots: int, limits: dict[str, int]) -> bool:
    return robots <= limits.get(planner, limits.get(planner.split(":")[0], 10**9))


def closed_main(args: argparse.Namespace, workers: int) -> None:
    """The closed-loop table: robots × planner × scheduler, each cell ``--sim-seconds`` simulated seconds."""
    robots = [int(r) for r in (args.robots if args.robots != "20,50,100,200,500" else "1000").split(",")]
    planners = args.planners if args.planners != "pibt,wecbs" else "pibt"
    schedulers = args.schedulers if args.schedulers != "fcfs,darts" else "darts"
    limits = _limits(args.max_robots or "")
    (args.out / "scenarios").mkdir(parents=True, exist_ok=True)
    scen = {n: make_closed_scenario(n, args.out / "scenarios", args.map) for n in robots}
    cells = [{"robots": n, "scenario": str(scen[n]), "planner": p, "scheduler": s, "seed": int(seed),
              "tasks": max(args.tasks, 20 * n), "sim_s": args.sim_seconds}
             for n in robots for p in planners.split(",") if _allowed(p, n, limits) for s in schedulers.split(",")
             for seed in args.seeds.split(",")]
    cells.sort(key=lambda c: -c["robots"])
    con = Console()
    with Progress(console=con) as prog:
        bar = prog.add_task(f"{len(cells)} closed-loop runs", total=len(cells))
        rows = run_cells(cells, args.executor, workers, args.address, lambda _r: prog.advance(bar), closed_cell)
    df = pd.DataFrame(rows)[CLOSED_COLUMNS].sort_values(["planner", "scheduler", "robots", "seed"])
    df.to_csv(args.out / "closed.csv", index=False)
    table = markdown_table(df)
    text = (f"# Closed-loop scale benchmark (every robot busy)\n\n`python benchmarks/scale.py --map {args.map.name} "
            f"--closed --robots {','.join(map(str, robots))} --planners {planners} --schedulers {schedulers} "
            f"--sim-seconds {args.sim_seconds} --seeds {args.seeds}"
            f"{' --max-robots ' + args.max_robots if args.max_robots else ''}"
            f"{' --workers ' + str(args.workers) if args.workers else ''}`\n\n"
            f"machine: {machine_line()}; {workers} worker(s); load_1min is the 1-minute load average when the "
            f"cell ended (2 cores, shared). moving_mean: robots whose cell changed, per step; busy_mean: robots "
            f"with a current task, per step; sim_per_wall: simulated s per wall s over the steps (setup apart); "
            f"planner_calls, fallbacks (calls that ended in the prioritized fallback), fallback_share "
            f"(fallbacks / planner_calls) and planner_s (wall seconds inside the planner) are the simulation's "
            f"own counters; fallback_reasons: the planner's fallbacks by what ended its search (a budget, the "
            f"deadline, infeasible, or invalid: a plan the validator refused).\n\n{table}\n")
    (args.out / "closed.md").write_text(text)
    con.print(table)
    con.print(f"machine: {machine_line()}")
    con.print("wrote " + ", ".join(str(p) for p in [args.out / "closed.csv", args.out / "closed.md"]))


if __name__ == "__main__":
    main()
